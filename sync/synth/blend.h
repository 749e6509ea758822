// Concatenating warped segments: ground-plane alignment, slerp blending at junctions, and foot pinning.
//
// Each segment is rotated about the up axis (detected per skeleton, motion::guess_up_axis) and
// translated along the ground so that, at its junction beat, its root stands where and faces how the
// previous segment's root does (Kim, Park & Shin 2003, section 5: "the next motion is translated and
// rotated to be aligned with the previous one"; heights are not touched, so the root height stays
// continuous once the blend is applied). Across a window that begins at the junction beat (dance.h) the
// two segments are mixed with a C1 smoothstep weight: root positions interpolated linearly, joint
// rotations slerped.
// While a foot is planted in both segments during the window, the root is shifted along the ground so
// that the planted foot ends the window where it started it (the slide the blend would cause is
// cancelled along the blend's own profile); the shift is kept for the rest of the output, so nothing
// jumps.
#pragma once

#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "motion/fk.h"
#include "motion/motion.h"
#include "motion/skeleton.h"
#include "sync/synth/time_warp.h"

namespace cadence::sync {

// The up axis and the two ground axes (a, b) of a skeleton's world frame, right-handed: a rotation by
// +yaw about `up` turns `a` towards `b`.
struct GroundFrame {
  motion::Axis up = motion::Axis::Y;
  int a = 2;  // ground axis that yaw 0 points along
  int b = 0;
};
GroundFrame ground_frame(motion::Axis up);

// Yaw (radians) of a root rotation: the angle in the ground plane, from `a` towards `b`, of the root's
// local axis `a` after rotation (falls back to the local axis `b` when `a` points along up).
double heading_rad(const GroundFrame& ground, const Eigen::Quaterniond& root_rotation);

// A rigid motion of the ground plane: rotate by yaw_rad about the up axis through the origin, then
// translate by `translation` (its up component is 0).
struct GroundTransform {
  double yaw_rad = 0.0;
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
};
Eigen::Vector3d apply_ground(const GroundFrame& ground, const GroundTransform& transform, const Eigen::Vector3d& point);
Eigen::Quaterniond apply_ground(const GroundFrame& ground, const GroundTransform& transform,
                                const Eigen::Quaterniond& rotation);

// The transform that moves a root at (from_position, from_rotation) onto the ground position and
// heading of (to_position, to_rotation); the height (up component) is left as it is.
GroundTransform align_on_ground(const GroundFrame& ground, const Eigen::Vector3d& from_position,
                                const Eigen::Quaterniond& from_rotation, const Eigen::Vector3d& to_position,
                                const Eigen::Quaterniond& to_rotation);

// Root position (the root's position channels; OFFSET when it has none) of frame f of a track.
Eigen::Vector3d track_root_position(const motion::Skeleton& skeleton, const PoseTrack& track, int frame);

// The track with its root (position channels and rotation) moved by `transform`.
PoseTrack transform_track(const motion::Skeleton& skeleton, const PoseTrack& track, const GroundFrame& ground,
                          const GroundTransform& transform);

// C1 blend weight: 0 for u <= 0, 1 for u >= 1, smoothstep 3u^2 - 2u^3 between.
double blend_weight(double u);


// Frame-by-frame mix of two tracks of equal length: positions (1 - w) a + w b, rotations slerp(a, b, w);
// weights has one value per frame in [0, 1].
PoseTrack blend_tracks(const PoseTrack& a, const PoseTrack& b, const std::vector<double>& weights);

// Foot pinning over frames [first, last] of `motion`: `planted` (one row per frame of the window, one
// column per foot point) marks where a foot point (index into forward_kinematics' points) is planted.
// The total ground drift of the planted feet over the window (two planted feet: their mean drift,
// counted only while planted) is cancelled by shifting the root along the ground with the C1 smoothstep
// profile of the blend, which follows a foot slid by the blend itself and keeps the root's velocity
// continuous; the shift reached at `last` is applied to every later frame. Returns the corrected motion.
motion::Motion pin_planted_feet(const motion::Motion& motion, const GroundFrame& ground,
                                const std::vector<int>& foot_points, int first, int last,
                                const std::vector<std::vector<bool>>& planted);

}  // namespace cadence::sync
