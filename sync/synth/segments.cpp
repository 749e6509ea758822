#include "sync/synth/segments.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <set>

#include "core/error.h"
#include "core/units.h"
#include "motion/fk.h"
#include "motion/rotation.h"

namespace cadence::sync {

bool same_joint_names(const motion::Skeleton& a, const motion::Skeleton& b) {
  if (a.joint_count() != b.joint_count()) return false;
  const std::set<std::string> names(a.names.begin(), a.names.end());
  return std::all_of(b.names.begin(), b.names.end(), [&](const std::string& n) { return names.count(n) > 0; });
}

std::optional<motion::Motion> retarget_by_name(const motion::Motion& motion, const motion::Skeleton& target) {
  if (!same_joint_names(motion.skeleton, target)) return std::nullopt;
  const motion::Skeleton& source = motion.skeleton;
  motion::Motion out;
  out.skeleton = target;
  out.frame_time_s = motion.frame_time_s;
  // Identical layout (names, order, channels): the channels carry over as they are.
  if (source.names == target.names && source.channels == target.channels) {
    out.channels = motion.channels;
    return out;
  }
  out.channels = motion::FrameMatrix::Zero(motion.frame_count(), target.channel_count());
  for (int tj = 0; tj < target.joint_count(); ++tj) {
    const int sj = source.find_joint(target.names[static_cast<std::size_t>(tj)]);
    const motion::EulerOrder t_order = motion::joint_euler_order(target, tj);
    const motion::EulerOrder s_order = motion::joint_euler_order(source, sj);
    const std::array<int, 3> t_rot = motion::rotation_columns(target, tj);
    const std::array<int, 3> s_rot = motion::rotation_columns(source, sj);
    const std::array<int, 3> t_pos = motion::position_columns(target, tj);
    const std::array<int, 3> s_pos = motion::position_columns(source, sj);
    for (int f = 0; f < motion.frame_count(); ++f) {
      for (int k = 0; k < 3; ++k)
        if (t_pos[static_cast<std::size_t>(k)] >= 0 && s_pos[static_cast<std::size_t>(k)] >= 0)
          out.channels(f, t_pos[static_cast<std::size_t>(k)]) = motion.channels(f, s_pos[static_cast<std::size_t>(k)]);
      if (t_rot[0] < 0) continue;
      Eigen::Vector3d s_angles = Eigen::Vector3d::Zero();
      for (int k = 0; k < 3; ++k)
        if (s_rot[static_cast<std::size_t>(k)] >= 0) s_angles[k] = motion.channels(f, s_rot[static_cast<std::size_t>(k)]);
      const Eigen::Vector3d t_angles =
          t_order == s_order ? s_angles
                             : motion::quaternion_to_euler(t_order, motion::euler_to_quaternion(s_order, s_angles));
      for (int k = 0; k < 3; ++k)
        if (t_rot[static_cast<std::size_t>(k)] >= 0) out.channels(f, t_rot[static_cast<std::size_t>(k)]) = t_angles[k];
    }
  }
  return out;
}

motion::Motion repair_rotation_glitches(const motion::Motion& motion, double max_speed_deg_s, double max_glitch_s,
                                        int* out_repaired_frames) {
  motion::Motion out = motion;
  int repaired = 0;
  const int frames = motion.frame_count();
  const double max_step = degrees_to_radians(max_speed_deg_s) * motion.frame_time_s;
  const int max_gap = std::max(1, static_cast<int>(std::lround(seconds_to_frames(max_glitch_s, motion.frame_time_s))));
  for (int j = 0; j < motion.skeleton.joint_count(); ++j) {
    const std::array<int, 3> columns = motion::rotation_columns(motion.skeleton, j);
    if (columns[0] < 0 || columns[2] < 0) continue;
    const motion::EulerOrder order = motion::joint_euler_order(motion.skeleton, j);
    auto rotation = [&](int f) {
      return motion::euler_to_quaternion(order, Eigen::Vector3d(motion.channels(f, columns[0]), motion.channels(f, columns[1]),
                                                                motion.channels(f, columns[2])));
    };
    Eigen::Quaterniond previous = rotation(0);
    for (int f = 1; f < frames; ++f) {
      const Eigen::Quaterniond q = rotation(f);
      if (previous.angularDistance(q) <= max_step) {
        previous = q;
        continue;
      }
      // A jump: find the first frame g that is back within reach of the last good frame f - 1.
      int g = -1;
      for (int k = f + 1; k < std::min(frames, f + max_gap + 1); ++k)
        if (previous.angularDistance(rotation(k)) <= max_step * (k - f + 1)) {
          g = k;
          break;
        }
      if (g < 0) {
        previous = q;  // a real fast turn, or a glitch that lasts: keep it
        continue;
      }
      const Eigen::Quaterniond target = rotation(g);
      for (int k = f; k < g; ++k) {
        const Eigen::Quaterniond fixed = previous.slerp(static_cast<double>(k - f + 1) / (g - f + 1), target);
        const Eigen::Vector3d angles = motion::quaternion_to_euler(order, fixed);
        for (int c = 0; c < 3; ++c) out.channels(k, columns[static_cast<std::size_t>(c)]) = angles[c];
        ++repaired;
      }
      previous = target;
      f = g;
    }
  }
  if (out_repaired_frames != nullptr) *out_repaired_frames = repaired;
  return out;
}

namespace {

// Root ground position and heading rotation of one frame (from the channel row).
struct RootFrame {
  Eigen::Vector3d position;
  Eigen::Quaterniond to_heading;  // rotates world vectors into the root's heading frame
};

RootFrame root_frame(const motion::Skeleton& skeleton, const double* row, const GroundFrame& ground) {
  const std::array<int, 3> pos = motion::position_columns(skeleton, 0);
  const std::array<int, 3> rot = motion::rotation_columns(skeleton, 0);
  Eigen::Vector3d p = skeleton.offsets.front();
  for (int k = 0; k < 3; ++k)
    if (pos[static_cast<std::size_t>(k)] >= 0) p[k] = row[pos[static_cast<std::size_t>(k)]];
  Eigen::Vector3d angles = Eigen::Vector3d::Zero();
  for (int k = 0; k < 3; ++k)
    if (rot[static_cast<std::size_t>(k)] >= 0) angles[k] = row[rot[static_cast<std::size_t>(k)]];
  const Eigen::Quaterniond q = motion::euler_to_quaternion(motion::joint_euler_order(skeleton, 0), angles);
  const double yaw = heading_rad(ground, q);
  p[static_cast<int>(ground.up)] = 0.0;
  return {p, Eigen::Quaterniond(Eigen::AngleAxisd(-yaw, Eigen::Vector3d::Unit(static_cast<int>(ground.up))))};
}

}  // namespace

BeatFeatures compute_beat_features(const BeatClip& clip, const GroundFrame& ground, double body_height,
                                   const FeatureOptions& options) {
  if (!(options.velocity_time_s > 0.0))
    throw ParameterError("features: velocity_time_s=" + std::to_string(options.velocity_time_s) + " must be > 0");
  if (!(body_height > 0.0)) throw ParameterError("features: body height must be > 0");
  const motion::Motion& m = clip.motion;
  const motion::FkOptions fk{};
  const int points = motion::fk_point_count(m.skeleton, fk);
  BeatFeatures out;
  out.points = points;
  out.values.resize(static_cast<Eigen::Index>(clip.beat_times_s.size()), 6 * points);
  std::vector<double> xyz(static_cast<std::size_t>(3 * points)), before(xyz.size()), after(xyz.size());
  const int last = m.frame_count() - 1;
  for (std::size_t b = 0; b < clip.beat_times_s.size(); ++b) {
    const int f = std::clamp(static_cast<int>(std::lround(seconds_to_frames(clip.beat_times_s[b], m.frame_time_s))), 0, last);
    const int f0 = std::max(f - 1, 0), f1 = std::min(f + 1, last);
    motion::pose_points(m.skeleton, m.channels.row(f).data(), fk, xyz.data());
    motion::pose_points(m.skeleton, m.channels.row(f0).data(), fk, before.data());
    motion::pose_points(m.skeleton, m.channels.row(f1).data(), fk, after.data());
    const RootFrame root = root_frame(m.skeleton, m.channels.row(f).data(), ground);
    const double span_s = f1 > f0 ? frames_to_seconds(f1 - f0, m.frame_time_s) : 1.0;
    for (int p = 0; p < points; ++p) {
      const std::size_t i = static_cast<std::size_t>(3 * p);
      const Eigen::Vector3d position(xyz[i], xyz[i + 1], xyz[i + 2]);
      const Eigen::Vector3d velocity =
          (Eigen::Vector3d(after[i], after[i + 1], after[i + 2]) - Eigen::Vector3d(before[i], before[i + 1], before[i + 2])) /
          span_s;
      const Eigen::Vector3d local = root.to_heading * (position - root.position) / body_height;
      const Eigen::Vector3d local_velocity = root.to_heading * velocity * (options.velocity_time_s / body_height);
      out.values.block<1, 3>(static_cast<Eigen::Index>(b), 3 * p) = local.transpose();
      out.values.block<1, 3>(static_cast<Eigen::Index>(b), 3 * points + 3 * p) = local_velocity.transpose();
    }
  }
  return out;
}

double transition_cost(const BeatFeatures& from, int from_beat, const BeatFeatures& to, int to_beat) {
  return (from.values.row(from_beat) - to.values.row(to_beat)).norm() / std::sqrt(static_cast<double>(from.points));
}

std::vector<double> compute_beat_energy(const BeatClip& clip) {
  const motion::Motion& m = clip.motion;
  std::vector<double> energy;
  if (clip.beat_times_s.size() < 2 || m.frame_count() < 2) return std::vector<double>(clip.beat_times_s.size() > 0 ? clip.beat_times_s.size() - 1 : 0, 0.0);
  const motion::PointMatrix points = motion::forward_kinematics(m);
  const int last = m.frame_count() - 1;
  const Eigen::Index count = points.cols() / 3;
  for (std::size_t b = 0; b + 1 < clip.beat_times_s.size(); ++b) {
    const int f0 = std::clamp(static_cast<int>(std::lround(seconds_to_frames(clip.beat_times_s[b], m.frame_time_s))), 0, last - 1);
    const int f1 = std::clamp(static_cast<int>(std::lround(seconds_to_frames(clip.beat_times_s[b + 1], m.frame_time_s))), f0 + 1, last);
    double sum = 0.0;
    for (int f = f0; f < f1; ++f) sum += (points.row(f + 1) - points.row(f)).squaredNorm();
    const double dt = m.frame_time_s;
    energy.push_back(0.5 * sum / (dt * dt) / static_cast<double>((f1 - f0) * count));
  }
  return energy;
}

}  // namespace cadence::sync
