// The built-in alignment check of a synthesized dance, measured on the motion as written (read the BVH
// back and pass it here), not on the plan.
//
// Motion beats are re-detected in the output with two detectors (motion/motion_beats.h):
//  - ST-PCA (centred sliding window, free of window-boundary artifacts): every extremum of the connected
//    PC curve (the paper's beats before regularization; motion::planning_beats, the same beats the
//    planner warps). The share for the grid-regularized beats alone (beat_times_s, which may settle on
//    half the music's tempo) is reported too, as grid_share;
//  - kinetic-velocity minima (the AIST++ motion beat, Li et al. 2021): every local minimum of the mean
//    joint speed (coarse_beat_frames).
// For each: per-music-beat offsets to the nearest motion beat, the share of music beats with a motion
// beat within ±tolerance_s, the chance level (the same motion beats against the music beats moved by
// ±20, ±25 and ±30 % of the local beat interval; mean share), the one-to-one F-measure, and the beat
// alignment score in both directions with sigma_s (over music beats: Bailando's direction; over motion
// beats: AIST++'s). Plus the speed-ratio range (per beat interval and instantaneous), and each
// junction's peak joint acceleration (max over points within ±junction_window_s) against the 99th
// percentile of the source clips' joint accelerations (sync/eval/metrics.h definitions).
#pragma once

#include <string>
#include <vector>

#include "motion/motion.h"
#include "motion/motion_beats.h"
#include "sync/eval/metrics.h"

namespace cadence::sync {

struct AlignmentCheckOptions {
  double tolerance_s = 0.070;                 // > 0
  double sigma_s = 0.050;                     // σ of the beat alignment score, > 0
  std::vector<double> chance_shifts = {-0.3, -0.25, -0.2, 0.2, 0.25, 0.3};  // fractions of a beat
  double junction_window_s = 0.15;            // half width of the window around a junction, > 0
  motion::MotionBeatOptions stpca{};          // method forced to stpca
  motion::MotionBeatOptions velocity{};       // method forced to velocity
};

struct DetectorCheck {
  std::string method;                // "stpca" or "velocity"
  std::vector<double> motion_beats_s;
  BeatAlignment alignment;           // offsets, share_matched, F, both scores (sync/eval/metrics.h)
  double chance_share = 0.0;         // mean share against the shifted music beats
  double above_chance = 0.0;         // share_matched - chance_share
  double grid_share = 0.0;           // stpca: share for the grid-agreeing beats (beat_times_s) only
  double tempo_bpm = 0.0;            // stpca: the detector's tempo of the output
};

struct AlignmentCheck {
  double tolerance_s = 0.0;
  double sigma_s = 0.0;
  DetectorCheck stpca;
  DetectorCheck velocity;
  double min_speed_ratio = 0.0;        // per beat interval, from the plan
  double max_speed_ratio = 0.0;
  double min_instant_speed = 0.0;      // of the time maps
  double max_instant_speed = 0.0;
  double band_min = 0.0, band_max = 0.0;
  std::vector<double> junction_times_s;
  std::vector<double> junction_peak_acceleration;  // units/s^2
  std::vector<double> junction_ratio;              // peak / source_p99_acceleration
  double source_p99_acceleration = 0.0;            // units/s^2
  double worst_junction_ratio = 0.0;               // 0 without junctions
};

struct AlignmentInputs {
  const motion::Motion* output = nullptr;             // the dance as written and read back
  std::vector<double> music_beats_s;
  std::vector<const motion::Motion*> sources;         // the source clips the dance used
  std::vector<double> junction_times_s;
  std::vector<double> speed_ratios;                   // per planned beat interval
  double min_instant_speed = 0.0, max_instant_speed = 0.0;
  double band_min = 0.0, band_max = 0.0;
};

// The motion beats the check compares with the music beats, for a detection by either method (seconds
// from frame 0, increasing): ST-PCA, motion::planning_beats (every extremum, the beats the planner
// warps); velocity, every local minimum of the mean joint speed (coarse_beat_frames). The report measures
// the same beats, so its figures and the dance's summary agree.
std::vector<double> alignment_beats_s(const motion::MotionBeats& beats, double frame_time_s);

// Every point acceleration of a clip at its interior frames (point_accelerations of its forward
// kinematics), units/s^2: the check's source percentile is taken over these values of all sources.
std::vector<double> source_accelerations(const motion::Motion& clip);

// Throws ParameterError for bad options or a missing output motion.
AlignmentCheck check_alignment(const AlignmentInputs& inputs, const AlignmentCheckOptions& options = {});

// The mean share of music beats matched when the music beats are moved by each fraction of their
// local beat interval (the chance level above).
double chance_share(const std::vector<double>& music_beats_s, const std::vector<double>& motion_beats_s,
                    const std::vector<double>& shifts, double tolerance_s);

// The check as a JSON object (text), keys with units.
std::string alignment_to_json(const AlignmentCheck& check);

// A few lines for the terminal.
std::string alignment_summary(const AlignmentCheck& check);

}  // namespace cadence::sync
