// Analytic two-bone leg IK (hip-knee-ankle) for pinning feet, the root height a pinned foot needs,
// and the IK weight of a contact.
//
// The solve is the law-of-cosines two-bone solution (the analytic limb solver of Tolani, Goswami &
// Badler 2000, "Real-time inverse kinematics techniques for anthropomorphic limbs", Graphical Models
// 62(5)), with:
// - the knee kept in the plane the animation gives it: the bend direction is the animated knee's
//   offset from the hip-target line (the foot's forward direction, ankle to toe, when the animated leg
//   is straight), so the knee never swaps sides;
// - no hyper-extension: the hip-to-ankle distance is softened near full reach (A. Nicholas 2012,
//   "Soft IK", the Softimage blog): d' = d up to a start, then start + w (1 - exp(-(d - start) / w))
//   with w = limit - start (C1, never past the limit). The start is soft_start * L (L = thigh + shin)
//   or the animation's own hip-to-ankle distance when that is longer, the limit max_reach * L or the
//   animation's distance when longer, so a target where the animation has its ankle is met exactly
//   and the knee never opens past max_reach's angle or the animation's, whichever is straighter. The
//   distance is also kept at least the one of min_knee_angle_rad (no folding onto the thigh). What is
//   left of the distance is reported as the shortfall;
// - the ankle's world orientation kept from the animation (the foot keeps its angle to the floor).
// Positions are world coordinates in file units; rotations follow motion/conventions.h.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "motion/contacts.h"
#include "motion/motion.h"
#include "motion/skeleton.h"

namespace cadence::motion {

struct LegIkOptions {
  double soft_start = 0.97;          // softening begins at this fraction of thigh + shin, (0, max_reach)
  double max_reach = 0.995;          // the softened distance approaches this fraction, (soft_start, 1)
  double min_knee_angle_rad = 0.35;  // smallest interior knee angle (20 degrees), [0, pi)
};

// Throws ParameterError naming the first option out of range.
void validate(const LegIkOptions& options);

struct TwoBoneSolution {
  Eigen::Vector3d knee = Eigen::Vector3d::Zero();   // new knee position
  Eigen::Vector3d ankle = Eigen::Vector3d::Zero();  // new ankle position (the target when reachable)
  double shortfall = 0.0;        // |target - ankle|, file units: > 0 when the target lies beyond the
                                 // softened reach or inside the folding limit
  double knee_angle_rad = 0.0;   // interior angle at the knee (pi = straight); < pi unless the
                                 // animated leg itself is straight
};

// The two-bone solve in world space: hip, knee and ankle where the animation puts them (the thigh and
// shin lengths are their distances), the ankle's target, and the direction the knee bends towards when
// the animated leg is straight (`straight_pole`, e.g. ankle to toe). Requires non-zero bone lengths.
TwoBoneSolution solve_two_bone(const Eigen::Vector3d& hip, const Eigen::Vector3d& knee, const Eigen::Vector3d& ankle,
                               const Eigen::Vector3d& target, const Eigen::Vector3d& straight_pole,
                               const LegIkOptions& options = {});

// Where softening starts and what it approaches (see above), file units.
struct LegReach {
  double start = 0.0;
  double limit = 0.0;
};
LegReach leg_reach(double thigh, double shin, double animated_distance, const LegIkOptions& options);

// The softened hip-to-ankle distance for a requested distance (see above).
double soft_reach(double distance, const LegReach& reach);

// Throws ParameterError when `leg` is not a chain hip -> knee -> ankle of `skeleton` (each the parent of
// the next) whose hip, knee and ankle have three rotation channels.
void check_leg(const Skeleton& skeleton, const LegChain& leg);

struct LegIkResult {
  double shortfall = 0.0;        // as in TwoBoneSolution, file units
  double knee_angle_rad = 0.0;   // interior knee angle after the solve
};

// Moves the ankle of `leg` in one frame towards `target` (world, file units) with weight in [0, 1]:
// the ankle goes to ankle + weight * (target - ankle), as far as the leg reaches. Rewrites the rotation
// channels of the hip, the knee and the ankle in out_frame_row (skeleton.channel_count() values,
// radians; read, then written) so that the ankle's world orientation stays as it was; every other
// channel, and so every joint outside the leg, is untouched (the toes follow the ankle rigidly). New
// Euler angles are the ones nearest the old (no 2 pi jumps between frames). Weight 0 leaves the row
// exactly as it was. The leg must have passed check_leg.
LegIkResult apply_leg_ik(const Skeleton& skeleton, const LegChain& leg, const Eigen::Vector3d& target, double weight,
                         const LegIkOptions& options, double* out_frame_row);

// The vertical root displacement (along `up`, file units, > 0 raises) nearest to zero that brings every
// target within `reach` of its hip once the hip moves with the root: |target_i - (hip_i + lift up)| <=
// reach_i for all i. When no lift serves every leg (a target too far away along the ground), the lift
// that minimizes the largest excess distance. Sizes must match; reach_i > 0. Empty input gives 0.
double root_lift_for_reach(const std::vector<Eigen::Vector3d>& hips, const std::vector<Eigen::Vector3d>& targets,
                           const std::vector<double>& reach, Axis up);

// Per frame IK weight of a foot's contacts (frame_count values): rising with the C1 smoothstep over a
// contact's first ease_frames frames (at most half the contact), 1 from there through its last frame,
// then falling over the ease_frames after it (the foot is lifting: whatever its goal still differs
// from the animation is given back in the air, not as a slide on the ground), 0 elsewhere; where the
// ramps of neighbouring contacts overlap, the larger weight. ease_frames >= 0.
std::vector<double> contact_weights(const std::vector<ContactInterval>& contacts, int frame_count, int ease_frames);

// Where a foot's ankle should be: per frame a world goal (file units) and an IK weight in [0, 1]
// (0: the animation's ankle; 1: the goal, as far as the leg reaches).
struct FootGoals {
  LegChain leg;
  std::vector<double> weight;            // one per frame of the motion
  std::vector<Eigen::Vector3d> ankle;    // one per frame; read where weight > 0
};

// Goals that keep a foot planted during its contacts while the output around it was edited (blended,
// aligned, root moved): in each contact the goal starts where output_path has the ankle at the
// contact's first frame and then moves as natural_path's ankle moves (its displacement since that
// frame), through the contact and the ease_frames after it: the played material's own in-contact
// motion (a heel roll) is kept, the slide an edit added is removed. The weight is
// contact_weights(contacts, frames, ease_frames). Both matrices are frames x
// 3 * points as forward_kinematics returns them (or any matrices with the leg's ankle point at the
// same index), of equal size; natural_path == output_path gives goals on the output's own path (a
// no-op). Throws ParameterError for matrices of different sizes or without the ankle point.
FootGoals contact_goals(const FootContacts& foot, const PointMatrix& natural_path, const PointMatrix& output_path,
                        int ease_frames);

struct PinOptions {
  LegIkOptions ik;
  double lift_smoothing_s = 0.2;   // the root lift is widened and averaged over +- this, s, >= 0
};

struct PinResult {
  Motion motion;
  std::vector<double> root_lift;   // per frame: root displacement along up, file units (> 0 raises)
  double max_shortfall = 0.0;      // largest distance a pinned ankle stayed from its goal, file units
  double max_knee_angle_rad = 0.0; // the straightest interior knee angle of a pinned leg (pi = straight)
};

// Moves each foot's ankle to its goals (apply_leg_ik per frame with the goal's weight). Where a goal
// would need a leg longer than the leg (farther than the softening start of leg_reach), the root first
// moves along `up` by root_lift_for_reach, widened (the largest need within +-lift_smoothing_s) and then
// averaged over the same window, so it moves smoothly and always far enough. The root needs a position
// channel along `up` to be lifted (without one the lift is 0 and the shortfall is reported). Throws
// ParameterError for bad options, a leg failing check_leg or goals of the wrong length.
PinResult pin_feet(const Motion& motion, const std::vector<FootGoals>& feet, Axis up, const PinOptions& options = {});

}  // namespace cadence::motion
