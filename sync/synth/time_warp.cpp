#include "sync/synth/time_warp.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <string>

#include "core/error.h"
#include "core/units.h"

namespace cadence::sync {

namespace {

// Index i of the cubic piece [x_i, x_{i+1}] holding x (clamped to the first / last piece).
std::size_t piece_of(const std::vector<double>& xs, double x) {
  const auto it = std::upper_bound(xs.begin(), xs.end(), x);
  const std::size_t i = it == xs.begin() ? 0 : static_cast<std::size_t>(it - xs.begin()) - 1;
  return std::min(i, xs.size() - 2);
}

// Allowed slope interval at a knot for an adjacent piece of secant d: [d - r, d + r] with
// r = min(max - d, d - min), which keeps the piece's speed inside [min, max] (see the header).
struct SlopeWindow {
  double lo, hi;
};
SlopeWindow window_for(double secant, double min_slope, double max_slope) {
  const double r = std::max(0.0, std::min(max_slope - secant, secant - min_slope));
  return {secant - r, secant + r};
}

}  // namespace

TimeMap fit_time_map(const std::vector<double>& target_times_s, const std::vector<double>& source_times_s,
                     double min_slope, double max_slope) {
  const std::size_t n = target_times_s.size();
  if (n != source_times_s.size())
    throw ParameterError("time map: " + std::to_string(n) + " target knots but " +
                         std::to_string(source_times_s.size()) + " source knots");
  if (n < 2) throw ParameterError("time map: needs at least 2 knots, got " + std::to_string(n));
  if (!(min_slope >= 0.0) || !(max_slope >= min_slope))
    throw ParameterError("time map: speed bounds [" + std::to_string(min_slope) + ", " +
                         std::to_string(max_slope) + "] must satisfy 0 <= min <= max");
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(target_times_s[i]) || !std::isfinite(source_times_s[i]))
      throw ParameterError("time map: knot " + std::to_string(i) + " is not finite");
    if (i > 0 && !(target_times_s[i] > target_times_s[i - 1]))
      throw ParameterError("time map: target knot " + std::to_string(i) + " (" +
                           std::to_string(target_times_s[i]) + " s) is not after the previous one");
    if (i > 0 && !(source_times_s[i] > source_times_s[i - 1]))
      throw ParameterError("time map: source knot " + std::to_string(i) + " (" +
                           std::to_string(source_times_s[i]) + " s) is not after the previous one");
  }
  TimeMap map{target_times_s, source_times_s, std::vector<double>(n)};
  std::vector<double> h(n - 1), d(n - 1);
  for (std::size_t i = 0; i + 1 < n; ++i) {
    h[i] = target_times_s[i + 1] - target_times_s[i];
    d[i] = (source_times_s[i + 1] - source_times_s[i]) / h[i];
  }
  map.slopes.front() = d.front();
  map.slopes.back() = d.back();
  for (std::size_t i = 1; i + 1 < n; ++i) {
    // Fritsch-Butland weighted harmonic mean of the neighbouring secants (both > 0 here).
    const double w1 = 2.0 * h[i] + h[i - 1];
    const double w2 = h[i] + 2.0 * h[i - 1];
    map.slopes[i] = (w1 + w2) / (w1 / d[i - 1] + w2 / d[i]);
  }
  for (std::size_t i = 0; i < n; ++i) {
    double lo = 0.0, hi = std::numeric_limits<double>::infinity();
    double gap_lo = 0.0, gap_hi = 0.0;
    bool empty = false;
    for (std::size_t piece : {i - 1, i}) {
      if (piece >= n - 1) continue;  // i - 1 wraps around for i == 0
      const SlopeWindow w = window_for(d[piece], min_slope, max_slope);
      if (w.lo > hi || w.hi < lo) {
        empty = true;
        gap_lo = std::min(hi, w.hi);
        gap_hi = std::max(lo, w.lo);
      }
      lo = std::max(lo, w.lo);
      hi = std::min(hi, w.hi);
    }
    // Neighbouring secants too far apart for any slope to keep both pieces in the band: split the
    // excess evenly between them.
    map.slopes[i] = empty ? 0.5 * (gap_lo + gap_hi) : std::clamp(map.slopes[i], lo, hi);
    map.slopes[i] = std::max(map.slopes[i], 1e-9);
  }
  return map;
}

double map_time(const TimeMap& map, double x) {
  const auto& xs = map.target_times_s;
  const auto& ys = map.source_times_s;
  if (x <= xs.front()) return ys.front() + (x - xs.front()) * map.slopes.front();
  if (x >= xs.back()) return ys.back() + (x - xs.back()) * map.slopes.back();
  const std::size_t i = piece_of(xs, x);
  const double h = xs[i + 1] - xs[i];
  const double t = (x - xs[i]) / h;
  const double t2 = t * t, t3 = t2 * t;
  return (2 * t3 - 3 * t2 + 1) * ys[i] + (t3 - 2 * t2 + t) * h * map.slopes[i] + (-2 * t3 + 3 * t2) * ys[i + 1] +
         (t3 - t2) * h * map.slopes[i + 1];
}

double map_speed(const TimeMap& map, double x) {
  const auto& xs = map.target_times_s;
  const auto& ys = map.source_times_s;
  if (x <= xs.front()) return map.slopes.front();
  if (x >= xs.back()) return map.slopes.back();
  const std::size_t i = piece_of(xs, x);
  const double h = xs[i + 1] - xs[i];
  const double t = (x - xs[i]) / h;
  const double d = (ys[i + 1] - ys[i]) / h;
  const double a = map.slopes[i] - d, b = map.slopes[i + 1] - d;
  // speed = d + a (3t^2 - 4t + 1) + b (3t^2 - 2t)
  return d + a * (3 * t * t - 4 * t + 1) + b * (3 * t * t - 2 * t);
}

Eigen::Vector2d speed_range(const TimeMap& map) {
  const auto& xs = map.target_times_s;
  const auto& ys = map.source_times_s;
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (std::size_t i = 0; i + 1 < xs.size(); ++i) {
    const double h = xs[i + 1] - xs[i];
    const double d = (ys[i + 1] - ys[i]) / h;
    const double a = map.slopes[i] - d, b = map.slopes[i + 1] - d;
    std::array<double, 3> ts = {0.0, 1.0, 0.0};
    int count = 2;
    if (std::abs(a + b) > 1e-15) {
      const double t_star = (4 * a + 2 * b) / (6 * (a + b));
      if (t_star > 0.0 && t_star < 1.0) ts[count++] = t_star;
    }
    for (int k = 0; k < count; ++k) {
      const double t = ts[static_cast<std::size_t>(k)];
      const double v = d + a * (3 * t * t - 4 * t + 1) + b * (3 * t * t - 2 * t);
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
  }
  return {lo, hi};
}

double invert_time(const TimeMap& map, double y) {
  const auto& xs = map.target_times_s;
  const auto& ys = map.source_times_s;
  if (y <= ys.front()) return xs.front() + (y - ys.front()) / map.slopes.front();
  if (y >= ys.back()) return xs.back() + (y - ys.back()) / map.slopes.back();
  const std::size_t i = piece_of(ys, y);
  double lo = xs[i], hi = xs[i + 1];
  for (int iteration = 0; iteration < 60; ++iteration) {
    const double mid = 0.5 * (lo + hi);
    (map_time(map, mid) < y ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

namespace {

struct JointTable {
  motion::EulerOrder order;
  std::array<int, 3> columns;  // rotation columns, -1 when absent
  bool has_rotation;
};

std::vector<JointTable> joint_tables(const motion::Skeleton& skeleton) {
  std::vector<JointTable> tables(static_cast<std::size_t>(skeleton.joint_count()));
  for (int j = 0; j < skeleton.joint_count(); ++j) {
    auto& t = tables[static_cast<std::size_t>(j)];
    t.order = motion::joint_euler_order(skeleton, j);
    t.columns = motion::rotation_columns(skeleton, j);
    t.has_rotation = t.columns[0] >= 0;
  }
  return tables;
}

Eigen::Vector3d joint_angles(const JointTable& t, const double* row) {
  Eigen::Vector3d a = Eigen::Vector3d::Zero();
  for (int k = 0; k < 3; ++k)
    if (t.columns[static_cast<std::size_t>(k)] >= 0) a[k] = row[t.columns[static_cast<std::size_t>(k)]];
  return a;
}

}  // namespace

PoseTrack sample_poses(const motion::Motion& motion, const std::vector<double>& source_times_s) {
  const int frames = static_cast<int>(source_times_s.size());
  const int channels = motion.skeleton.channel_count();
  const int joints = motion.skeleton.joint_count();
  const int last = motion.frame_count() - 1;
  PoseTrack track;
  track.positions.resize(frames, channels);
  track.rotations.resize(frames, 4 * joints);
  if (frames == 0) return track;
  const std::vector<JointTable> tables = joint_tables(motion.skeleton);
  for (int f = 0; f < frames; ++f) {
    const double position = std::clamp(seconds_to_frames(source_times_s[static_cast<std::size_t>(f)],
                                                         motion.frame_time_s),
                                       0.0, static_cast<double>(last));
    const int i0 = std::min(static_cast<int>(std::floor(position)), last);
    const int i1 = std::min(i0 + 1, last);
    const double alpha = position - i0;
    track.positions.row(f) = (1.0 - alpha) * motion.channels.row(i0) + alpha * motion.channels.row(i1);
    const double* r0 = motion.channels.row(i0).data();
    const double* r1 = motion.channels.row(i1).data();
    for (int j = 0; j < joints; ++j) {
      const JointTable& t = tables[static_cast<std::size_t>(j)];
      Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
      if (t.has_rotation) {
        const Eigen::Quaterniond q0 = motion::euler_to_quaternion(t.order, joint_angles(t, r0));
        q = alpha > 0.0 ? q0.slerp(alpha, motion::euler_to_quaternion(t.order, joint_angles(t, r1))) : q0;
      }
      set_track_rotation(track, f, j, q);
    }
  }
  return track;
}

Eigen::Vector3d continuous_euler(const motion::EulerOrder& order, const Eigen::Quaterniond& rotation,
                                 const Eigen::Vector3d& previous) {
  return motion::nearest_equivalent_euler(motion::quaternion_to_euler(order, rotation), previous);
}

motion::Motion poses_to_motion(const motion::Skeleton& skeleton, const PoseTrack& track, double frame_time_s) {
  motion::Motion out;
  out.skeleton = skeleton;
  out.frame_time_s = frame_time_s;
  out.channels = track.positions;
  const std::vector<JointTable> tables = joint_tables(skeleton);
  for (int j = 0; j < skeleton.joint_count(); ++j) {
    const JointTable& t = tables[static_cast<std::size_t>(j)];
    if (!t.has_rotation) continue;
    Eigen::Vector3d previous = Eigen::Vector3d::Zero();
    for (int f = 0; f < track.frame_count(); ++f) {
      const Eigen::Quaterniond q = track_rotation(track, f, j);
      // A joint with fewer than three rotation channels must keep the absent angles at zero, so only
      // the first solution (2-pi shifts aside) is valid for it.
      const bool full = t.columns[2] >= 0;
      Eigen::Vector3d angles = f == 0 || !full ? motion::quaternion_to_euler(t.order, q)
                                               : continuous_euler(t.order, q, previous);
      if (f > 0 && !full)
        for (int k = 0; k < 3; ++k)
          if (t.columns[static_cast<std::size_t>(k)] >= 0) angles[k] = motion::wrap_angle_near(angles[k], previous[k]);
      for (int k = 0; k < 3; ++k)
        if (t.columns[static_cast<std::size_t>(k)] >= 0) out.channels(f, t.columns[static_cast<std::size_t>(k)]) = angles[k];
      previous = angles;
    }
  }
  return out;
}

}  // namespace cadence::sync
