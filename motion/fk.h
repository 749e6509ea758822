// Forward kinematics: world positions of every joint and End Site per frame (motion/conventions.h).
#pragma once

#include <Eigen/Core>

#include "motion/motion.h"

namespace cadence::motion {

// Points are the joints (skeleton order) followed by the End Sites (file order).
using PointMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

struct FkOptions {
  bool include_end_sites = true;   // append the End Sites after the joints
  bool relative_to_root = false;   // subtract the root joint's world position (root translation removed;
                                   // root orientation kept), as Short-Term PCA wants
};

// frames x (3 * points): x, y, z of point p in columns 3p, 3p+1, 3p+2, file units.
PointMatrix forward_kinematics(const Motion& motion, const FkOptions& options = {});

// Number of points forward_kinematics returns per frame.
int fk_point_count(const Skeleton& skeleton, const FkOptions& options = {});

// World positions of one frame (frame_row: skeleton.channel_count() values, radians) into out_xyz
// (3 * fk_point_count values). No allocation; the per-frame kernel behind forward_kinematics.
void pose_points(const Skeleton& skeleton, const double* frame_row, const FkOptions& options, double* out_xyz);

// The world up axis of the animation: over up to 64 evenly spaced frames, the mean direction from the
// legs' centroid to the torso's centroid (motion/skeleton.h torso_and_legs), its dominant axis. Turning
// about the vertical cancels the horizontal parts; the vertical part keeps its sign. Without a
// torso/legs split: the axis of the largest median extent. A clip without frames gives the rest pose's
// guess_up_axis.
Axis guess_world_up_axis(const Motion& motion);

}  // namespace cadence::motion
