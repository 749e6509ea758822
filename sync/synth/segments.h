// What the dance planner chooses from: database clips on one output skeleton, their motion beats, and
// per-beat pose features for transition costs.
//
// Clips whose joint names are the output skeleton's (same set of names, any order, any rotation order)
// are usable; their rotations are copied by joint name (converted between Euler orders through
// quaternions), the root's position channels by axis. Clips of other rigs are retargeted onto the output
// skeleton before they get here (dance.h select_usable_clips, motion/retarget.h) or skipped.
//
// Beat features (Kim, Park & Shin 2003, section 4.2 compare joint positions and velocities at the
// candidate transition): at each motion beat, every FK point (joints and End Sites) relative to the
// root's ground position, in the root's heading frame (so a transition is compared after the next
// segment's root is aligned on the ground plane, as blend.h will align it), and the points' velocities
// in the same frame times `velocity_time_s`; all divided by the body height, so costs are unitless
// (an RMS distance in body heights).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "motion/contacts.h"
#include "motion/motion.h"
#include "sync/synth/blend.h"

namespace cadence::sync {

struct BeatClip {
  std::string name;                     // for messages and the plan (path relative to the database)
  motion::Motion motion;                // on the output skeleton
  std::vector<double> beat_times_s;     // motion beats, s from frame 0, strictly increasing
  std::vector<double> energy_per_beat;  // beat_times_s.size() - 1 values (between consecutive beats), or
                                        // empty (then computed from the motion by compute_beat_energy)
  double beat_confidence = 1.0;         // the detector's confidence in the clip's beats, [0, 1]
  int source_rig = 0;                   // in a ClipDatabase: its source rig (index into ClipDatabase::rigs)
  bool retargeted = false;              // true when motion::retarget put it on the output skeleton
  std::optional<motion::ClipContacts> contacts = std::nullopt;  // the source clip's foot contacts when known and not
                                                 // retargeted (ClipInput::contacts), else empty
};

// True when both skeletons have the same set of joint names.
bool same_joint_names(const motion::Skeleton& a, const motion::Skeleton& b);

// The motion's rotations (and root position channels) copied by joint name onto `target`; nullopt when
// the joint names differ. Frame time and frame count are kept.
std::optional<motion::Motion> retarget_by_name(const motion::Motion& motion, const motion::Skeleton& target);

// Repairs rotation glitches of a clip (CMU toe and finger joints flip between two poses for a few
// frames): where a joint turns faster than max_speed_deg_s between two frames, the frames up to the
// first one back within reach of the last good frame (at most max_glitch_s later) are replaced by the
// slerp between the good frames; otherwise the jump is kept (a real fast turn). Returns the repaired
// clip and, in out_repaired_frames when not null, how many joint-frames were replaced.
motion::Motion repair_rotation_glitches(const motion::Motion& motion, double max_speed_deg_s = 2000.0,
                                        double max_glitch_s = 0.15, int* out_repaired_frames = nullptr);

struct FeatureOptions {
  double velocity_time_s = 0.1;  // weight of velocities: a velocity counts as the displacement it makes
                                 // in this time, s, > 0
};

struct BeatFeatures {
  Eigen::MatrixXd values;  // beats x (6 * points): positions then velocities * velocity_time_s, in the
                           // root's heading frame, body heights
  int points = 0;          // FK points per frame
};

// Features of every beat of a clip. body_height > 0 (file units). Throws ParameterError for bad options.
BeatFeatures compute_beat_features(const BeatClip& clip, const GroundFrame& ground, double body_height,
                                   const FeatureOptions& options = {});

// Transition cost between two feature rows: RMS point distance (positions and weighted velocities),
// body heights.
double transition_cost(const BeatFeatures& from, int from_beat, const BeatFeatures& to, int to_beat);

// Mean kinetic energy per unit mass of the FK points between consecutive beats, (units / s)^2 / 2
// (the index's definition): beat_times_s.size() - 1 values.
std::vector<double> compute_beat_energy(const BeatClip& clip);

}  // namespace cadence::sync
