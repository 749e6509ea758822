#include "motion/rotation.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>
#include <numbers>

namespace cadence::motion {

namespace {

Eigen::Vector3d unit_axis(int axis) { return Eigen::Vector3d::Unit(axis); }

// +1 when (i, j, k) is an even permutation of (X, Y, Z) (XYZ, YZX, ZXY), -1 otherwise.
double parity_sign(const EulerOrder& order) { return (order[1] - order[0] + 3) % 3 == 1 ? 1.0 : -1.0; }

}  // namespace

Eigen::Matrix3d euler_to_matrix(const EulerOrder& order, const Eigen::Vector3d& angles_rad) {
  return euler_to_quaternion(order, angles_rad).toRotationMatrix();
}

Eigen::Quaterniond euler_to_quaternion(const EulerOrder& order, const Eigen::Vector3d& angles_rad) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(angles_rad[0], unit_axis(order[0]))) *
         Eigen::Quaterniond(Eigen::AngleAxisd(angles_rad[1], unit_axis(order[1]))) *
         Eigen::Quaterniond(Eigen::AngleAxisd(angles_rad[2], unit_axis(order[2])));
}

// For R = R_i(a) R_j(b) R_k(c) with s the parity sign of (i, j, k):
//   R(i,k) = s sin b,  R(j,k) = -s sin a cos b,  R(k,k) = cos a cos b,
//   R(i,j) = -s cos b sin c,  R(i,i) = cos b cos c.
// At cos b = 0 only a + s' c is defined; we set c = 0 and read a from R(k,j) = s sin a, R(j,j) = cos a.
Eigen::Vector3d matrix_to_euler(const EulerOrder& order, const Eigen::Matrix3d& rotation) {
  const int i = order[0], j = order[1], k = order[2];
  assert(i != j && j != k && i != k);
  const double s = parity_sign(order);
  const double sin_b = std::clamp(s * rotation(i, k), -1.0, 1.0);
  const double cos_b = std::hypot(rotation(i, i), rotation(i, j));
  Eigen::Vector3d angles;
  angles[1] = std::atan2(sin_b, cos_b);
  constexpr double kGimbalEpsilon = 1e-12;
  if (cos_b > kGimbalEpsilon) {
    angles[0] = std::atan2(-s * rotation(j, k), rotation(k, k));
    angles[2] = std::atan2(-s * rotation(i, j), rotation(i, i));
  } else {
    angles[0] = std::atan2(s * rotation(k, j), rotation(j, j));
    angles[2] = 0.0;
  }
  return angles;
}

Eigen::Vector3d quaternion_to_euler(const EulerOrder& order, const Eigen::Quaterniond& rotation) {
  return matrix_to_euler(order, rotation.normalized().toRotationMatrix());
}

double wrap_angle_near(double angle, double reference) {
  constexpr double kTwoPi = 2.0 * std::numbers::pi;
  return angle + kTwoPi * std::round((reference - angle) / kTwoPi);
}

Eigen::Vector3d nearest_euler(const EulerOrder& order, const Eigen::Matrix3d& rotation, const Eigen::Vector3d& reference) {
  return nearest_equivalent_euler(matrix_to_euler(order, rotation), reference);
}

Eigen::Vector3d nearest_equivalent_euler(const Eigen::Vector3d& a, const Eigen::Vector3d& reference) {
  // R_i(a) R_j(b) R_k(c) = R_i(a + pi) R_j(pi - b) R_k(c + pi) for any Tait-Bryan order.
  const Eigen::Vector3d b(a[0] + std::numbers::pi, std::numbers::pi - a[1], a[2] + std::numbers::pi);
  Eigen::Vector3d best = a;
  double best_distance = std::numeric_limits<double>::infinity();
  for (const Eigen::Vector3d& candidate : {a, b}) {
    Eigen::Vector3d wrapped;
    for (int k = 0; k < 3; ++k) wrapped[k] = wrap_angle_near(candidate[k], reference[k]);
    const double distance = (wrapped - reference).squaredNorm();
    if (distance < best_distance) {
      best_distance = distance;
      best = wrapped;
    }
  }
  return best;
}

EulerOrder joint_euler_order(const Skeleton& skeleton, int joint) {
  EulerOrder order{};
  int n = 0;
  bool used[3] = {false, false, false};
  for (ChannelType t : skeleton.channels[static_cast<std::size_t>(joint)]) {
    if (!is_rotation(t) || n == 3) continue;
    order[static_cast<std::size_t>(n++)] = channel_axis(t);
    used[channel_axis(t)] = true;
  }
  if (n == 0) return {2, 1, 0};
  // Fewer than three rotation channels: the absent axes follow (their angle is always zero).
  for (int axis : {2, 1, 0})
    if (n < 3 && !used[axis]) order[static_cast<std::size_t>(n++)] = axis;
  return order;
}

std::array<int, 3> rotation_columns(const Skeleton& skeleton, int joint) {
  std::array<int, 3> columns = {-1, -1, -1};
  const auto& channels = skeleton.channels[static_cast<std::size_t>(joint)];
  const int first = skeleton.first_channel[static_cast<std::size_t>(joint)];
  int n = 0;
  for (std::size_t c = 0; c < channels.size() && n < 3; ++c)
    if (is_rotation(channels[c])) columns[static_cast<std::size_t>(n++)] = first + static_cast<int>(c);
  return columns;
}

std::array<int, 3> position_columns(const Skeleton& skeleton, int joint) {
  std::array<int, 3> columns = {-1, -1, -1};
  const auto& channels = skeleton.channels[static_cast<std::size_t>(joint)];
  const int first = skeleton.first_channel[static_cast<std::size_t>(joint)];
  for (std::size_t c = 0; c < channels.size(); ++c)
    if (!is_rotation(channels[c]))
      columns[static_cast<std::size_t>(channel_axis(channels[c]))] = first + static_cast<int>(c);
  return columns;
}

}  // namespace cadence::motion
