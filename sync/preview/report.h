// The alignment preview report: one self-contained HTML page (inline SVG, JS and CSS; no network; opens
// from disk) showing how a motion lines up with a music file, plus the same metrics as JSON and as a
// terminal summary. See docs/report.md for the page, the metrics and their parameters.
//
// The page holds: timelines on a shared zoomable time axis (music waveform and onset envelope with beats
// and downbeats; the song's sections as labelled bands; the motion's connected ST-PCA curve with its beats; per-beat offsets in ms colored by
// size; the plan's segments as blocks; the speed ratio with its allowed band); a stick figure (front and
// side views) that plays in sync with an <audio> element, flashing on music and motion beats, with a
// playhead, play/pause and scrubbing; and a metrics table with each definition and parameter.
// Big inputs stay light: drawn curves are decimated to at most max_curve_points min/max pairs, the
// skeleton is resampled to skeleton_fps and stored as delta-coded integer positions.
//
// Workflow: fill a ReportInput (make_report_input does it from the libraries' results), compute the
// metrics, then render the page and/or the JSON.
#pragma once

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "audio/analyze.h"
#include "motion/fk.h"
#include "motion/motion.h"
#include "motion/motion_beats.h"
#include "motion/skeleton.h"
#include "sync/synth/dance.h"
#include "sync/eval/metrics.h"
#include "sync/eval/variety.h"

namespace cadence::sync {

// A uniformly sampled curve: values[i] belongs to time start_s + i * step_s.
struct SampledCurve {
  double start_s = 0.0;
  double step_s = 0.0;          // > 0 when values is non-empty
  std::vector<double> values;
};

// One segment of a synthesized dance, as the plan lists it.
struct ReportSegment {
  std::string clip;              // source clip name
  int source_first_frame = 0;    // source frames used, inclusive
  int source_last_frame = 0;
  double start_s = 0.0;          // span in the output (music) time
  double end_s = 0.0;
  int first_music_beat = -1;     // music beat indices covered, -1 when unknown
  int last_music_beat = -1;
  double transition_cost = kNaN; // cost of the transition into this segment (NaN for the first)
};

// Playback speed ratio held over [start_s, end_s) of the output: source seconds played per output
// second (1 = unchanged, > 1 faster than the source).
struct SpeedSpan {
  double start_s = 0.0;
  double end_s = 0.0;
  double ratio = 1.0;
};

// The junctions of a dance and the reference of their acceleration ratio (sync/eval/metrics.h
// measure_junction_acceleration), as the synthesizer measured its bound.
struct ReportJunctions {
  std::vector<double> junction_times_s;   // the middles of the junction blends
  double window_s = 0.0;                  // ± window of the peak (half the widest blend window); 0: unknown
  double source_p99_acceleration = kNaN;  // 99th percentile of the used source clips' joint accelerations
};

// Foot skating by the measures of motion/foot_skating.h: Lodge's skating ratio (skating over contact
// frames, the mean of the two feet; the ground is the motion's floor, motion::clip_ground_height, not
// Lodge's first-frame toe height) and EDGE's PFC (low is better), on world positions scaled to metres
// by the rig's leg length. NaN when the rig has not two legs (motion::find_legs).
struct SkatingFigures {
  double ratio = kNaN;
  double contact_frames = 0.0;  // Lodge contact frames, summed over the feet (over sources: weighted mean)
  double pfc = kNaN;
};

// The figures of one motion; `up` is its world up axis (motion::guess_world_up_axis).
SkatingFigures measure_skating_figures(const motion::Motion& motion, motion::Axis up);

// The figures of a dance's source clips, each used clip measured whole (on the database's up axis) and
// weighted by the output time its segments fill (end_s - start_s): what the dance would score if it
// skated as much as the material it plays. NaN without segments or legs.
SkatingFigures source_skating_figures(const DanceResult& dance);

// One line for the terminal: "foot skating: ratio D (sources S), PFC D (sources S), N contact frames".
std::string skating_summary(const SkatingFigures& motion, const SkatingFigures& sources);

// "feet held across junctions: 2 slid (up to 0.04 m/s), 1 released, 3 in place\n" (DanceResult::foot_moves);
// empty without moves.
std::string foot_moves_summary(const std::vector<JunctionFootMove>& moves);

// The character's mean facing direction in the ground plane: the sum over frames and both feet of the
// ankle-to-toe direction projected on the ground (a heading mean that long stretches facing one way
// dominate), normalized; world axes, unit length. Zero when the rig has not two legs or the sum
// vanishes.
Eigen::Vector3d mean_facing(const motion::Motion& motion, motion::Axis up);

// What the report shows of a dance plan.
struct ReportPlan {
  std::vector<ReportSegment> segments;    // in time order
  std::vector<SpeedSpan> speed;           // in time order
  double band_min = 0.8;                  // allowed speed-ratio band
  double band_max = 1.25;
  ReportJunctions junctions;              // none: no junction metric
  SkatingFigures source_skating;          // source_skating_figures (NaN: unknown)
};

// One foot's contacts (motion::detect_contacts on the motion), for the timeline.
struct ReportFootContacts {
  std::string foot;                                    // the ankle joint's name
  std::vector<std::pair<double, double>> intervals_s;  // times of each contact's first and last frame, s
};

struct ReportInput {
  std::string title = "Cadence alignment report";
  std::string motion_label;   // what the page calls the inputs (file names)
  std::string music_label;    // empty: motion-only preview
  std::string plan_label;     // empty: no plan
  std::string audio_src;      // URL of the music for <audio>, relative to the report; empty: no audio

  // Music. Empty beats and curves when there is no music.
  bool has_music = false;
  double music_duration_s = 0.0;
  double music_tempo_bpm = 0.0;
  std::vector<double> music_beats_s;      // ascending
  std::vector<double> music_downbeats_s;  // subset of music_beats_s, may be empty
  SampledCurve waveform_peak;             // peak |sample| per bucket, full scale 1
  SampledCurve onset_envelope;            // onset strength, dimensionless
  std::vector<audio::Section> music_sections;  // the song's sections (audio/structure.h), in order; may be
                                               // empty; drawn as labelled bands (A, B, A', ...)

  // Motion (the output BVH, or the clip previewed).
  double frame_time_s = 0.0;              // > 0
  motion::PointMatrix points;             // frames x (3 * points) world positions, file units
  std::vector<int> point_parents;         // per point: parent point index, -1 for the root
  motion::Axis up = motion::Axis::Y;
  double body_height = 0.0;               // rest-pose height along `up`, file units, > 0
  std::vector<int> foot_points;           // see find_foot_points
  SkatingFigures skating;                 // measure_skating_figures of the motion
  Eigen::Vector3d facing = Eigen::Vector3d::Zero();  // mean_facing: the preview's front view looks at it
  std::vector<ReportFootContacts> contacts;  // per leg (none without two legs), drawn on the timeline
  SampledCurve motion_curve;              // the connected ST-PCA curve, file units
  std::vector<double> motion_beats_s;     // ST-PCA motion beats, ascending
  double motion_tempo_bpm = 0.0;
  std::string motion_beat_method;         // e.g. "ST-PCA PC1, window 0.5 s"
  std::vector<double> velocity_beats_s;   // kinetic-velocity minima (AIST++ motion beats); may be empty

  ReportPlan plan;                        // empty when there is no plan
};

struct ReportOptions {
  AlignmentOptions alignment;
  FootSkateOptions foot_skate;
  int max_curve_points = 4000;      // drawn curves keep at most this many min/max buckets, >= 100
  double skeleton_fps = 30.0;       // stick-figure frames stored in the page (interpolated when drawn),
                                    // [1, 240]; never more than the motion's own rate
  double position_step_fraction = 0.001;  // skeleton positions quantized to this * body height, (0, 0.05]
};

struct ReportMetrics {
  bool has_music = false;
  bool has_plan = false;
  double duration_s = 0.0;           // of the motion
  double frame_time_s = 0.0;
  double music_tempo_bpm = 0.0;
  double motion_tempo_bpm = 0.0;
  std::string motion_beat_method;
  BeatAlignment alignment;           // ST-PCA motion beats against the music beats
  bool has_velocity_beats = false;
  BeatAlignment velocity_alignment;  // kinetic-velocity minima against the music beats
  SpeedRange speed;                  // over the plan's speed spans
  double speed_band_min = 0.0;
  double speed_band_max = 0.0;
  std::size_t segment_count = 0;
  VarietyMetrics variety;            // over the plan's segments (sync/eval/variety.h), source frames taken
                                     // linearly between each segment's first and last
  JunctionAcceleration junctions;    // at the plan's junctions (empty without them)
  FootSkate foot_skate;
  SkatingFigures skating;            // the motion's (ReportInput::skating)
  SkatingFigures source_skating;     // its sources' (ReportPlan::source_skating; NaN without a dance)
  ReportOptions options;             // the parameters used
};

// Throws ParameterError for an inconsistent input (frame_time_s <= 0, point_parents of the wrong
// size, body_height <= 0) or options out of range.
ReportMetrics compute_report_metrics(const ReportInput& input, const ReportOptions& options = {});

// The metrics as pretty-printed JSON, units in key names.
std::string report_metrics_json(const ReportMetrics& metrics);

// A few lines for the terminal.
std::string report_summary(const ReportMetrics& metrics);

// The whole HTML page. Throws ParameterError like compute_report_metrics.
std::string render_report_html(const ReportInput& input, const ReportMetrics& metrics,
                               const ReportOptions& options = {});

// Fills a ReportInput from a motion (the output BVH or a clip), its motion beats (ST-PCA, with the
// curve) and optional velocity-minima beats and music analysis (nullptr: motion-only preview).
// Points come from forward_kinematics with End Sites; labels and plan fields are left to the caller.
ReportInput make_report_input(const motion::Motion& motion, const motion::MotionBeats& beats,
                              const motion::MotionBeats* velocity_beats, const audio::MusicAnalysis* music);

// The same, detecting the motion beats itself: ST-PCA with `beat_options` (method forced to stpca) and
// the kinetic-velocity minima baseline. Throws ParameterError for bad beat options.
ReportInput prepare_report_input(const motion::Motion& motion, const audio::MusicAnalysis* music,
                                 const motion::MotionBeatOptions& beat_options = {});

// The URL of `target` relative to the directory `from_dir` (forward slashes, each path segment
// percent-encoded where a URL needs it), for <audio src> in a page written to from_dir.
std::string relative_url(const std::filesystem::path& target, const std::filesystem::path& from_dir);

// Renders the page and writes it atomically to `path`. Throws IoError when it cannot be written.
void write_report_html(const std::filesystem::path& path, const ReportInput& input, const ReportMetrics& metrics,
                       const ReportOptions& options = {});

// The plan of a synthesized dance for the report: one block per segment (clip, the source frames its
// time map plays over the segment's span, music beats, transition cost into it), the speed ratio of
// every knot interval (source interval / music interval, as the planner bounds it) over that interval
// of the music, and the planner's allowed band. `music` are the beats the dance was planned on.
ReportPlan report_plan_from_dance(const DanceResult& dance, const MusicBeats& music);

// `cadence dance --report`: re-detects the motion beats of the written dance `written` (the BVH read
// back; ST-PCA and kinetic-velocity minima), takes the plan of `dance`, computes the metrics and writes the page atomically to report_path; the
// page's <audio> points at music_path relative to the page. Returns the metrics (for a summary).
ReportMetrics write_dance_report(const std::filesystem::path& report_path, const motion::Motion& written,
                                 const DanceResult& dance, const MusicBeats& music_beats,
                                 const audio::MusicAnalysis& music, const std::filesystem::path& music_path, const std::string& motion_label,
                                 const std::string& plan_label, const ReportOptions& options = {});

}  // namespace cadence::sync
