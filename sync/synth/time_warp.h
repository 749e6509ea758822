// Time warping: a monotone C1 time map through beat correspondences, and resampling a clip along it.
//
// The time map is a piecewise cubic Hermite interpolant with the slopes of PCHIP (Fritsch & Carlson,
// "Monotone piecewise cubic interpolation", SIAM J. Numer. Anal. 17(2), 1980; the weighted harmonic
// mean of Fritsch & Butland 1984, as in SciPy's PchipInterpolator): through strictly increasing knots
// it is strictly increasing and continuously differentiable, so playback speed changes smoothly.
// Departures: the end slopes are the end secants (PCHIP's three-point formula can set a zero end slope,
// which would freeze the clip for a moment); the slopes are then limited so that the speed inside every
// interval stays within [min_slope, max_slope] whenever the interval's own secant and its neighbours'
// allow it (for a Hermite cubic with secant d and end slopes d + a, d + b, |speed - d| <= max(|a|, |b|)).
// Outside the knots the map continues linearly with the end slopes.
//
// Resampling (sample_poses): positions (root translation, any position channel) are interpolated
// linearly between the two neighbouring frames, joint rotations are slerped as unit quaternions;
// poses_to_motion writes the rotations back as Euler angles in each joint's own channel order, choosing
// among the equivalent angle triples the one nearest the previous frame (no 360-degree flips).
#pragma once

#include <limits>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "motion/motion.h"
#include "motion/rotation.h"

namespace cadence::sync {

struct TimeMap {
  std::vector<double> target_times_s;  // knots on the output (music) time axis, strictly increasing
  std::vector<double> source_times_s;  // knots on the clip's time axis, strictly increasing
  std::vector<double> slopes;          // d source / d target at each knot (the playback speed), > 0
};

// Fits the map through (target_times_s[i], source_times_s[i]); at least 2 knots, both strictly
// increasing and finite; 0 < min_slope <= max_slope bound the speed as described above. Throws
// ParameterError naming the offending knot otherwise.
TimeMap fit_time_map(const std::vector<double>& target_times_s, const std::vector<double>& source_times_s,
                     double min_slope = 0.0, double max_slope = std::numeric_limits<double>::infinity());

// Source time (s) for an output time (s); linear beyond the end knots.
double map_time(const TimeMap& map, double target_time_s);
// Playback speed d source / d target at an output time.
double map_speed(const TimeMap& map, double target_time_s);
// Inverse map: the output time at which the source time is reached (bisection; linear beyond the ends).
double invert_time(const TimeMap& map, double source_time_s);
// Smallest and largest speed of the map over [knots.front(), knots.back()] (exact per cubic piece).
Eigen::Vector2d speed_range(const TimeMap& map);

// Poses of one skeleton as quaternions, one row per frame.
struct PoseTrack {
  motion::FrameMatrix positions;  // frames x skeleton.channel_count(); only position columns are used
  Eigen::MatrixXd rotations;      // frames x (4 * joints): w, x, y, z of each joint's local rotation
  int frame_count() const { return static_cast<int>(positions.rows()); }
};

// Quaternion of joint j in frame f of a track.
inline Eigen::Quaterniond track_rotation(const PoseTrack& track, int frame, int joint) {
  const auto r = track.rotations.row(frame);
  return {r[4 * joint], r[4 * joint + 1], r[4 * joint + 2], r[4 * joint + 3]};
}
inline void set_track_rotation(PoseTrack& track, int frame, int joint, const Eigen::Quaterniond& q) {
  auto r = track.rotations.row(frame);
  r[4 * joint] = q.w();
  r[4 * joint + 1] = q.x();
  r[4 * joint + 2] = q.y();
  r[4 * joint + 3] = q.z();
}

// Samples `motion` at the given source times (s, clamped to [0, duration]): positions lerped,
// rotations slerped between the neighbouring frames. The motion must have at least one frame.
PoseTrack sample_poses(const motion::Motion& motion, const std::vector<double>& source_times_s);

// Converts a track back to channel values (radians, each joint's own Euler order), Euler angles kept
// continuous from frame to frame. `skeleton` is the track's skeleton.
motion::Motion poses_to_motion(const motion::Skeleton& skeleton, const PoseTrack& track, double frame_time_s);

// Channel values of one joint as Euler angles nearest to `previous` (radians, file order) among the
// triples that give `rotation` (2-pi shifts and the second Tait-Bryan solution).
Eigen::Vector3d continuous_euler(const motion::EulerOrder& order, const Eigen::Quaterniond& rotation,
                                 const Eigen::Vector3d& previous);

}  // namespace cadence::sync
