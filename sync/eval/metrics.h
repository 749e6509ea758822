// Alignment-report metrics that src/core/beat_metrics.h does not already provide: summaries of per-beat
// offsets, the beat-alignment bundle of the report (share within ±tolerance, F-measure, the beat
// alignment score in both published directions), speed-ratio range, the junction acceleration ratio, and foot skate during ground contacts.
//
// Times in seconds, positions in the motion file's own length unit ("units"). Point matrices are
// frames x (3 * points) world positions, as motion::forward_kinematics returns them.
//
// Foot skate (after the contact-gated foot-sliding measures of the character-animation literature,
// e.g. Ling et al. 2020, "Character controllers using motion VAEs", and the foot-skating metric of
// Zhang et al. 2018, "Mode-adaptive neural networks for quadruped motion control"): a foot point is
// in contact in a frame when its height above its floor is below contact_height_fraction * body height.
// The floor is per point (so an ankle's resting height does not count as air) and local: the lowest
// height of the point within ±floor_window_s (mocap floors drift by several cm over a take), but never
// more than max_floor_drift_fraction * body height above the point's global floor (its
// floor_percentile-th percentile), so a leg held up for longer than the window stays in the air.
// Skate is the horizontal (ground-plane) speed of the point by central difference over
// ±speed_baseline_s / 2 (longer than a frame, so marker jitter at 120 fps is not counted as sliding), at
// frames where the point is in contact over that whole baseline. Height-only contact is deliberate:
// gating on speed too would hide the very sliding being measured.
#pragma once

#include <cstddef>
#include <limits>
#include <string>
#include <vector>

#include "motion/fk.h"
#include "motion/skeleton.h"

namespace cadence::sync {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Summary of signed offsets (s), e.g. nearest motion beat - music beat. NaN entries (no beat to
// compare with) are skipped; all fields are NaN when nothing is left.
struct OffsetSummary {
  std::size_t count = 0;       // finite offsets summarized
  double mean_s = kNaN;        // signed mean: > 0 means the motion is late
  double median_abs_s = kNaN;  // median of |offset|
  double p95_abs_s = kNaN;     // 95th percentile of |offset| (linear interpolation)
  double max_abs_s = kNaN;
};
OffsetSummary summarize_offsets(const std::vector<double>& offsets_s);

struct AlignmentOptions {
  double tolerance_s = 0.070;  // a music beat is matched when a motion beat lies within ±tolerance_s, > 0
  double sigma_s = 0.050;      // σ of the beat alignment score, > 0
};

struct BeatAlignment {
  std::size_t music_beat_count = 0;
  std::size_t motion_beat_count = 0;
  std::vector<double> offsets_s;  // per music beat (ascending): nearest motion beat - music beat; NaN
                                  // for every beat when there are no motion beats
  OffsetSummary offsets;
  double share_matched = 0.0;     // share of music beats with a motion beat within ±tolerance
  double f_measure = 0.0;         // one-to-one F-measure within ±tolerance (mir_eval)
  double score_over_music = 0.0;  // beat alignment score averaged over the music beats (Siyao et al.
                                  // 2022, Bailando, direction)
  double score_over_motion = 0.0; // averaged over the motion beats (Li et al. 2021, AIST++ direction)
};

// Throws ParameterError when tolerance_s or sigma_s is not > 0. Empty lists are valid (zero scores).
BeatAlignment measure_beat_alignment(const std::vector<double>& music_beats_s,
                                     const std::vector<double>& motion_beats_s,
                                     const AlignmentOptions& options = {});

// Range of a speed-ratio curve (output time per source time, 1 = unchanged) against an allowed band.
struct SpeedRange {
  std::size_t count = 0;         // finite samples
  double min_ratio = kNaN;
  double max_ratio = kNaN;
  double share_outside = 0.0;    // share of samples outside [band_min, band_max] (beyond 1e-9)
};
SpeedRange measure_speed_range(const std::vector<double>& ratios, double band_min, double band_max);

// Acceleration magnitude |p(f+1) - 2 p(f) + p(f-1)| / dt² of every point at every interior frame
// (frames x points, units/s²; the first and last rows are 0). Requires frame_time_s > 0.
Eigen::MatrixXd point_accelerations(const motion::PointMatrix& points, double frame_time_s);

// The junction acceleration ratio, the one junction metric (the synthesizer's bound, the alignment
// check, the dance summary and the report all use this function): at each junction time (the middle of
// its blend), the peak joint acceleration (point_accelerations, max over points and interior frames
// within ±window_s), divided by the reference `source_p99`, the 99th percentile of the joint
// accelerations of the source clips the dance used (junction_reference_p99). A ratio near 1 means the
// junction moves no harder than the sources' hardest 1 %.
struct JunctionAcceleration {
  std::vector<double> junction_times_s;  // as given
  double window_s = 0.0;                 // as given
  double source_p99 = kNaN;              // the reference, as given, units/s²
  std::vector<double> peak_per_junction; // units/s²; NaN for a junction outside the clip
  std::vector<double> ratio_per_junction;  // peak / source_p99 (0 when source_p99 is not > 0)
  double worst_ratio = 0.0;              // max of the finite ratios; 0 without junctions
  double worst_peak = kNaN;              // the peak of the junction holding it, units/s²
  double worst_time_s = kNaN;            // that junction's time
};

// Throws ParameterError when frame_time_s or window_s is not > 0.
JunctionAcceleration measure_junction_acceleration(const motion::PointMatrix& points, double frame_time_s,
                                                   const std::vector<double>& junction_times_s, double window_s,
                                                   double source_p99);

// The reference of the ratio: the 99th percentile (linear interpolation) of the source clips' joint
// accelerations (every point, every interior frame; sync/eval/alignment.h source_accelerations), 0 when
// there are none.
double junction_reference_p99(std::vector<double> source_accelerations);

struct FootSkateOptions {
  double contact_height_fraction = 0.03;   // contact when height above the floor < this * body height, > 0
  double floor_window_s = 1.5;             // the local floor is the lowest height within ± this, s, > 0
  double max_floor_drift_fraction = 0.15;  // ... capped at the global floor + this * body height, > 0
  double floor_percentile = 2.0;           // percentile of a point's heights taken as its global floor
  double speed_baseline_s = 0.05;          // central-difference baseline of the sliding speed, s, >= 0
                                           // (at least one frame each side)
  double slide_speed_fraction = 0.1;       // "sliding" when horizontal speed > this * body height per s
};

struct FootSkate {
  std::vector<int> foot_points;        // point indices measured
  double body_height = 0.0;            // units, as given
  std::size_t contact_frames = 0;      // frames measured in contact (over the whole speed baseline),
                                       // summed over foot points
  std::size_t frames = 0;              // frames with a full baseline, summed over foot points
  double contact_share = 0.0;          // contact_frames / frames
  double mean_speed = kNaN;            // mean horizontal speed during contact, units/s
  double p95_speed = kNaN;             // its 95th percentile, units/s
  double sliding_share = kNaN;         // share of contact frames faster than slide_speed_fraction * height/s
  double mean_speed_heights = kNaN;    // mean_speed / body_height, body heights per s
};

// Throws ParameterError for frame_time_s <= 0, body_height <= 0, a foot point outside the matrix, or
// options out of range. No foot points or fewer than 2 frames give zero counts and NaN speeds.
FootSkate measure_foot_skate(const motion::PointMatrix& points, double frame_time_s,
                             const std::vector<int>& foot_points, motion::Axis up, double body_height,
                             const FootSkateOptions& options = {});

// The foot points of a skeleton, in forward_kinematics order (joints, then End Sites): for each of the
// two End Sites lowest in the rest pose (the toe tips of a standing rig), the End Site itself unless it
// coincides with its joint (offset below 1e-3 of the rest height), its parent joint (toe or ball) and
// that joint's parent (ankle). Only End Sites in the lowest quarter of the rest pose's height count.
std::vector<int> find_foot_points(const motion::Skeleton& skeleton, motion::Axis up);

}  // namespace cadence::sync
