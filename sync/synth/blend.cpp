#include "sync/synth/blend.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "motion/rotation.h"

namespace cadence::sync {

GroundFrame ground_frame(motion::Axis up) {
  const int u = static_cast<int>(up);
  return {up, (u + 1) % 3, (u + 2) % 3};
}

double heading_rad(const GroundFrame& ground, const Eigen::Quaterniond& root_rotation) {
  const Eigen::Vector3d forward = root_rotation * Eigen::Vector3d::Unit(ground.a);
  if (std::hypot(forward[ground.a], forward[ground.b]) > 1e-6) return std::atan2(forward[ground.b], forward[ground.a]);
  // The root's `a` axis points straight up: read the heading off its `b` axis, which yaw 0 puts at +90°.
  const Eigen::Vector3d side = root_rotation * Eigen::Vector3d::Unit(ground.b);
  return std::atan2(side[ground.b], side[ground.a]) - 0.5 * std::numbers::pi;
}

namespace {
Eigen::Quaterniond yaw_rotation(const GroundFrame& ground, double yaw_rad) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::Unit(static_cast<int>(ground.up))));
}
}  // namespace

Eigen::Vector3d apply_ground(const GroundFrame& ground, const GroundTransform& transform, const Eigen::Vector3d& point) {
  return yaw_rotation(ground, transform.yaw_rad) * point + transform.translation;
}

Eigen::Quaterniond apply_ground(const GroundFrame& ground, const GroundTransform& transform,
                                const Eigen::Quaterniond& rotation) {
  return yaw_rotation(ground, transform.yaw_rad) * rotation;
}

GroundTransform align_on_ground(const GroundFrame& ground, const Eigen::Vector3d& from_position,
                                const Eigen::Quaterniond& from_rotation, const Eigen::Vector3d& to_position,
                                const Eigen::Quaterniond& to_rotation) {
  GroundTransform t;
  t.yaw_rad = heading_rad(ground, to_rotation) - heading_rad(ground, from_rotation);
  const Eigen::Vector3d rotated = yaw_rotation(ground, t.yaw_rad) * from_position;
  t.translation = to_position - rotated;
  t.translation[static_cast<int>(ground.up)] = 0.0;
  return t;
}

Eigen::Vector3d track_root_position(const motion::Skeleton& skeleton, const PoseTrack& track, int frame) {
  const std::array<int, 3> columns = motion::position_columns(skeleton, 0);
  Eigen::Vector3d p = skeleton.offsets.front();
  for (int k = 0; k < 3; ++k)
    if (columns[static_cast<std::size_t>(k)] >= 0) p[k] = track.positions(frame, columns[static_cast<std::size_t>(k)]);
  return p;
}

PoseTrack transform_track(const motion::Skeleton& skeleton, const PoseTrack& track, const GroundFrame& ground,
                          const GroundTransform& transform) {
  PoseTrack out = track;
  const std::array<int, 3> columns = motion::position_columns(skeleton, 0);
  const bool has_position = columns[0] >= 0 && columns[1] >= 0 && columns[2] >= 0;
  const Eigen::Quaterniond yaw = yaw_rotation(ground, transform.yaw_rad);
  for (int f = 0; f < track.frame_count(); ++f) {
    if (has_position) {
      const Eigen::Vector3d p = yaw * track_root_position(skeleton, track, f) + transform.translation;
      for (int k = 0; k < 3; ++k) out.positions(f, columns[static_cast<std::size_t>(k)]) = p[k];
    }
    set_track_rotation(out, f, 0, (yaw * track_rotation(track, f, 0)).normalized());
  }
  return out;
}

double blend_weight(double u) {
  if (u <= 0.0) return 0.0;
  if (u >= 1.0) return 1.0;
  return u * u * (3.0 - 2.0 * u);
}

PoseTrack blend_tracks(const PoseTrack& a, const PoseTrack& b, const std::vector<double>& weights) {
  PoseTrack out = a;
  const int joints = static_cast<int>(a.rotations.cols() / 4);
  for (int f = 0; f < a.frame_count(); ++f) {
    const double w = weights[static_cast<std::size_t>(f)];
    out.positions.row(f) = (1.0 - w) * a.positions.row(f) + w * b.positions.row(f);
    for (int j = 0; j < joints; ++j)
      set_track_rotation(out, f, j, track_rotation(a, f, j).slerp(w, track_rotation(b, f, j)).normalized());
  }
  return out;
}

motion::Motion pin_planted_feet(const motion::Motion& motion, const GroundFrame& ground,
                                const std::vector<int>& foot_points, int first, int last,
                                const std::vector<std::vector<bool>>& planted) {
  motion::Motion out = motion;
  const std::array<int, 3> columns = motion::position_columns(motion.skeleton, 0);
  if (columns[ground.a] < 0 || columns[ground.b] < 0 || foot_points.empty()) return out;
  first = std::max(first, 0);
  last = std::min(last, motion.frame_count() - 1);
  if (last < first) return out;
  const motion::FkOptions fk_options{};
  std::vector<double> points(static_cast<std::size_t>(3 * motion::fk_point_count(motion.skeleton, fk_options)));
  const std::size_t feet = foot_points.size();
  std::vector<Eigen::Vector2d> anchor(feet);
  std::vector<bool> anchored(feet, false);
  Eigen::Vector2d shift = Eigen::Vector2d::Zero();  // root shift along (a, b) applied so far
  for (int f = first; f <= last; ++f) {
    motion::pose_points(motion.skeleton, motion.channels.row(f).data(), fk_options, points.data());
    Eigen::Vector2d drift_sum = Eigen::Vector2d::Zero();
    int drifting = 0;
    for (std::size_t k = 0; k < feet; ++k) {
      const std::size_t p = static_cast<std::size_t>(3 * foot_points[k]);
      // Foot position as it would be with the current frame's correction (uncorrected + shift).
      const Eigen::Vector2d ground_position(points[p + static_cast<std::size_t>(ground.a)] + shift[0],
                                            points[p + static_cast<std::size_t>(ground.b)] + shift[1]);
      const bool is_planted = planted[static_cast<std::size_t>(f - first)][k];
      if (!is_planted) {
        anchored[k] = false;
        continue;
      }
      if (!anchored[k]) {
        anchored[k] = true;
        anchor[k] = ground_position;
        continue;
      }
      drift_sum += ground_position - anchor[k];
      ++drifting;
    }
    if (drifting > 0) shift -= drift_sum / drifting;
  }
  // The exact per-frame pin would switch the root's correction velocity on and off with the contacts
  // (an acceleration spike); the blend slides a planted foot from where one segment puts it to where
  // the other does along the blend weight, so the same C1 smoothstep profile of the total shift
  // cancels it and keeps the root's velocity continuous at both ends of the window.
  const double span = std::max(1, last - first);
  for (int f = first; f <= last; ++f) {
    const double w = blend_weight(static_cast<double>(f - first) / span);
    out.channels(f, columns[ground.a]) += w * shift[0];
    out.channels(f, columns[ground.b]) += w * shift[1];
  }
  for (int f = last + 1; f < motion.frame_count(); ++f) {
    out.channels(f, columns[ground.a]) += shift[0];
    out.channels(f, columns[ground.b]) += shift[1];
  }
  return out;
}

}  // namespace cadence::sync
