// The dance synthesizer end to end: usable clips -> beat graph -> plan (plan.h) -> time warp per
// segment (time_warp.h) -> aligned, blended concatenation (blend.h) -> one Motion covering the music.
//
// Rendering: segment i plays its clip along the PCHIP time map through its knots (music beat time,
// motion beat time), clamped to the clip (a clip that runs out holds its pose; the planner charges for
// that); the first segment is played from the music start, the last to the music end, by linear
// extension of the map. Segment i is aligned on the ground onto segment i - 1 at their junction beat
// and mixed with it over a window that begins at the junction beat (junction_blend_windows_s): the beat
// and the approach to it are segment i - 1's own, so its accent survives (a window centred on the beat
// mixes two movements there; measured in docs/dance-synthesis.md). Planted feet are pinned during the mix (blend.h). The output frame rate is the first
// usable clip's, or `frame_time_s`. The rendering stages are in render.h (private to this library).
//
// Junction bound: after rendering, each junction's acceleration ratio (sync/eval/metrics.h
// measure_junction_acceleration: peak joint acceleration within half the widest blend window of the
// blend's middle over the 99th percentile of the used source clips' joint accelerations, the one
// junction metric the alignment check and the report show too) is computed; the jumps of junctions above
// max_junction_acceleration_ratio are removed from the beat graph and the dance is planned
// again (at most max_replans times, and while a plan remains; otherwise the plan with the lowest worst
// ratio is kept, with a warning). With the foot IK the re-plans judge the junctions on the dance before
// the IK, and the IK's correction is then eased where it alone puts a junction over the bound
// (foot_ik.h bound_foot_correction); the ratios reported are the written motion's.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "motion/contacts.h"
#include "motion/motion.h"
#include "sync/eval/variety.h"
#include "sync/synth/plan.h"
#include "sync/synth/rig.h"
#include "sync/synth/segments.h"
#include "sync/synth/time_warp.h"

namespace cadence::sync {

// A database clip before the skeleton check.
struct ClipInput {
  std::string name;                     // path relative to the database
  motion::Motion motion;
  std::vector<double> beat_times_s;     // motion beats (the motion's real accents), s
  std::vector<double> energy_per_beat;  // beat_times_s.size() - 1 values, or empty
  double beat_confidence = 1.0;         // the detector's confidence in the clip's beats, [0, 1]
  std::optional<motion::ClipContacts> contacts = std::nullopt;  // its foot contacts when known (the index's), else empty
};

struct ClipDatabase {
  motion::Skeleton skeleton;            // the output skeleton
  motion::Axis up = motion::Axis::Y;    // the animation's up axis (motion::guess_world_up_axis, clips' vote)
  double body_height = 0.0;             // rest height along the rest pose's up axis, file units
  std::vector<BeatClip> clips;          // usable clips, on `skeleton`
  std::vector<std::string> warnings;    // one per skipped clip, naming it and why
  std::string skeleton_choice;          // how the output skeleton was chosen (empty: given by the caller)
  std::vector<std::string> rigs;        // the source rigs of the usable clips, by joint count, naming family
                                        // (motion::find_joint_roles) and first clip ("43-joint daz rig of a.bvh");
                                        // each clip's BeatClip::source_rig indexes them
};

// The usable clips on one output skeleton. The output skeleton is `rig`'s, or when null that of the rig
// (set of joint names) whose clips with at least 2 beats hold the most beats, ties going to the rig met
// first; that rig's first clip gives the skeleton, and skeleton_choice says so. The first clip with at
// least 2 beats on the output rig (its joint names) comes first in `clips`, so the output frame rate is
// its own (DanceOptions::frame_time_s); the others keep their input order. Each clip with at least 2
// motion beats is used:
//  - with the output skeleton's joint names, its channels are copied by name (retarget_by_name);
//  - otherwise, when its rig maps onto the output skeleton (motion::map_joints, the required roles of
//    both rigs found), it is retargeted (motion::retarget, onto `rig` or the chosen clip, whose frames
//    give the output's world up axis). Its beats are the input's (detected on the source clip) moved by
//    an added T-pose frame the retargeting left out (beats before it are dropped); the source's frame
//    time is kept; its energy per beat is recomputed on the output skeleton (units of the output rig).
// The rest are skipped with a warning naming the clip and why (too few beats, missing joint roles).
// `joint_map` (a --joint-map file) is used for the clips of another rig that it applies to
// (joint_map_applies, sync/synth/rig.h: their rig holds every source joint it names); a map that applies to
// no clip gives a warning. Throws ParseError for a map line naming an output joint the output skeleton
// lacks (or map_joints' errors), Error when no clip is usable.
ClipDatabase select_usable_clips(std::vector<ClipInput> inputs, const motion::Motion* rig = nullptr,
                                 const motion::JointMap& joint_map = {});

// "2 rigs, 5 retargeted onto the output skeleton": how many source rigs the usable clips of `database`
// (or, with `used`, those clip indices) come from, and how many of them were retargeted.
std::string rig_usage_summary(const ClipDatabase& database, const std::vector<int>* used = nullptr);

struct DanceOptions {
  PlanOptions plan;
  FeatureOptions features;
  double blend_window_s = 0.3;          // shortest junction blend window, s, > 0 (see junction_blend_windows_s)
  double blend_window_beats = 0.75;     // the window is at least this many local motion-beat periods, >= 0
  double frame_time_s = 0.0;            // output frame time, s; 0: the first usable clip's
  bool pin_feet = true;
  double contact_height_fraction = 0.04;  // a foot is planted below floor + this * body height ...
  double contact_speed_fraction = 0.5;    // ... moving slower than this * body height per second
  bool foot_ik = true;                  // hold feet in contact in the played material with leg IK (foot_ik.h)
  double foot_ik_ease_s = 0.1;          // the IK weight's ramps at each contact's ends, s, >= 0
  double foot_slide_max_m_s = 0.0;      // a held foot a junction put elsewhere slides there over its contact
                                        // when no faster than this, m/s, >= 0 (0: never, it is set down
                                        // after the contact; foot_ik.h, docs/feet.md)
  double max_junction_acceleration_ratio = 2.0;  // junction peak / source p99 bound, > 0 (0: unchecked)
  int max_replans = 40;                 // re-plans allowed to meet it, >= 0
};

struct RenderedSegment {
  TimeMap map;                 // music time -> clip time
  double start_s = 0.0;        // the span of the output it owns (junction to junction)
  double end_s = 0.0;
  double min_speed = 0.0;      // instantaneous playback speed range over its span
  double max_speed = 0.0;
  double held_s = 0.0;         // output time during which the clip had run out (pose held)
};

// How a foot standing in both clips at a junction was carried over it (sync/synth/foot_ik.h).
struct JunctionFootMove {
  int transition = 0;       // index into plan.transitions
  std::string foot;         // the ankle joint's name
  std::string move;         // "none": the two clips put it within 1 cm; "slide": slid to where the incoming
                            // clip puts it over its whole contact; "release": held, and set down where
                            // the incoming clip puts it after the contact (the slide would be too fast);
                            // "held to the end": the contact lasts to the dance's end
  double distance_m = 0.0;  // ground-plane distance between the two places
  double start_s = 0.0;     // the contact's start, output time
  double over_s = 0.0;      // the contact's duration
  double speed_m_s = 0.0;   // distance_m / over_s: the slide's speed
};

struct DanceResult {
  ClipDatabase database;
  BeatGraph graph;
  DancePlan plan;
  std::vector<RenderedSegment> segments;
  std::vector<double> junction_times_s;  // one per transition: the middle of its blend (junction beat + window / 2)
  std::vector<double> blend_windows_s;   // one per transition, as used
  double blend_window_s = 0.0;           // the widest of them (without transitions: blend_window_s)
  std::vector<double> junction_acceleration_ratio;  // per transition: peak / source p99 (see above)
  double worst_junction_ratio = 0.0;     // their max
  double source_p99_acceleration = 0.0;  // the ratio's reference (junction_reference_p99 of the used clips)
  double junction_window_s = 0.0;        // the ratio's window: half the widest blend window
  int replans = 0;                       // plans made again to meet the junction bound
  std::vector<std::string> warnings;     // e.g. the bound could not be met
  std::vector<JunctionFootMove> foot_moves;  // per junction, per foot held across it (empty without foot IK)
  motion::Motion motion;                 // the dance, on database.skeleton
};

// The source frame `segment` plays at output time output_s: its time map, clamped to the clip, rounded
// to the clip's nearest frame.
int source_frame_at(const RenderedSegment& segment, const motion::Motion& clip, double output_s);

// All stages. Throws Error when there are too few usable beats, ParameterError for bad options.
DanceResult synthesize_dance(ClipDatabase database, const MusicBeats& music, const DanceOptions& options = {});

// What each output frame of a rendered dance plays: frame f (at f * frame_time_s) belongs to the segment
// whose span [start_s, end_s) holds it (the last one to the end) and plays its clip at the segment's time
// map, clamped to the clip (a clip that ran out holds its last pose).
std::vector<PlayedFrame> played_frames(const DanceResult& result);

// The variety of a dance (sync/eval/variety.h) over played_frames, tolerance half the output frame time.
VarietyMetrics dance_variety(const DanceResult& result);

// A short summary for the terminal: segments, beats covered, speed range, worst transition, variety.
std::string dance_summary(const DanceResult& result, const MusicBeats& music);

}  // namespace cadence::sync
