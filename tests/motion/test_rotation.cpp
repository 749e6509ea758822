#include <catch2/catch.hpp>

#include <cmath>
#include <numbers>
#include <random>

#include "motion/rotation.h"

using namespace cadence::motion;

namespace {

const EulerOrder kOrders[6] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};

Eigen::Matrix3d axis_matrix(int axis, double angle) {
  // Written out element by element, independently of Eigen's AngleAxis.
  const double c = std::cos(angle), s = std::sin(angle);
  Eigen::Matrix3d m;
  if (axis == 0) m << 1, 0, 0, 0, c, -s, 0, s, c;
  if (axis == 1) m << c, 0, s, 0, 1, 0, -s, 0, c;
  if (axis == 2) m << c, -s, 0, s, c, 0, 0, 0, 1;
  return m;
}

}  // namespace

TEST_CASE("euler_to_matrix composes the axes in file order (intrinsic)", "[motion][rotation]") {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> angle(-3.0, 3.0);
  for (const EulerOrder& order : kOrders) {
    for (int trial = 0; trial < 20; ++trial) {
      const Eigen::Vector3d a(angle(rng), angle(rng), angle(rng));
      const Eigen::Matrix3d expected =
          axis_matrix(order[0], a[0]) * axis_matrix(order[1], a[1]) * axis_matrix(order[2], a[2]);
      CHECK(euler_to_matrix(order, a).isApprox(expected, 1e-12));
      CHECK(euler_to_quaternion(order, a).toRotationMatrix().isApprox(expected, 1e-12));
    }
  }
}

TEST_CASE("matrix_to_euler inverts euler_to_matrix for all six orders", "[motion][rotation]") {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> outer(-3.1, 3.1), middle(-1.5, 1.5);
  for (const EulerOrder& order : kOrders) {
    for (int trial = 0; trial < 50; ++trial) {
      const Eigen::Vector3d a(outer(rng), middle(rng), outer(rng));
      const Eigen::Vector3d back = matrix_to_euler(order, euler_to_matrix(order, a));
      CHECK((back - a).cwiseAbs().maxCoeff() < 1e-9);
      const Eigen::Vector3d from_q = quaternion_to_euler(order, euler_to_quaternion(order, a));
      CHECK((from_q - a).cwiseAbs().maxCoeff() < 1e-9);
    }
  }
}

TEST_CASE("matrix_to_euler at gimbal lock gives the same rotation with the last angle zero",
          "[motion][rotation]") {
  const double half_pi = std::numbers::pi / 2.0;
  for (const EulerOrder& order : kOrders) {
    for (double middle : {half_pi, -half_pi}) {
      const Eigen::Vector3d a(0.3, middle, -0.4);
      const Eigen::Matrix3d r = euler_to_matrix(order, a);
      const Eigen::Vector3d back = matrix_to_euler(order, r);
      CHECK(back[2] == 0.0);
      CHECK(back[1] == Approx(middle).margin(1e-9));
      CHECK(euler_to_matrix(order, back).isApprox(r, 1e-9));
    }
  }
}

TEST_CASE("joint orders and columns come from the channel list", "[motion][rotation]") {
  Skeleton s;
  s.names = {"root", "arm", "hand", "fixed"};
  s.parents = {-1, 0, 1, 2};
  s.offsets.assign(4, Eigen::Vector3d::Zero());
  s.channels = {{ChannelType::Xposition, ChannelType::Yposition, ChannelType::Zposition, ChannelType::Yrotation,
                 ChannelType::Xrotation, ChannelType::Zrotation},
                {ChannelType::Zrotation, ChannelType::Yposition, ChannelType::Xrotation},
                {ChannelType::Xrotation, ChannelType::Zrotation, ChannelType::Yrotation},
                {}};
  index_channels(s);
  CHECK(joint_euler_order(s, 0) == EulerOrder{1, 0, 2});
  CHECK(rotation_columns(s, 0) == std::array<int, 3>{3, 4, 5});
  CHECK(position_columns(s, 0) == std::array<int, 3>{0, 1, 2});
  // Two rotation channels: the absent axis follows with no column.
  CHECK(joint_euler_order(s, 1) == EulerOrder{2, 0, 1});
  CHECK(rotation_columns(s, 1) == std::array<int, 3>{6, 8, -1});
  CHECK(position_columns(s, 1) == std::array<int, 3>{-1, 7, -1});
  CHECK(joint_euler_order(s, 2) == EulerOrder{0, 2, 1});
  CHECK(joint_euler_order(s, 3) == EulerOrder{2, 1, 0});
  CHECK(rotation_columns(s, 3) == std::array<int, 3>{-1, -1, -1});
}

TEST_CASE("nearest_euler picks the solution and the wrap nearest the reference", "[motion][rotation]") {
  const EulerOrder order = {2, 0, 1};  // ZXY
  const Eigen::Vector3d angles(0.3, 0.2, -0.4);
  const Eigen::Matrix3d r = euler_to_matrix(order, angles);
  // Near the angles themselves, and near the same angles shifted by whole turns.
  CHECK((nearest_euler(order, r, angles) - angles).norm() < 1e-12);
  const Eigen::Vector3d turned = angles + Eigen::Vector3d(2 * std::numbers::pi, -2 * std::numbers::pi, 4 * std::numbers::pi);
  CHECK((nearest_euler(order, r, turned) - turned).norm() < 1e-12);
  // Near the other Tait-Bryan branch (a + pi, pi - b, c + pi), which is the same rotation.
  const Eigen::Vector3d other(angles[0] + std::numbers::pi, std::numbers::pi - angles[1], angles[2] + std::numbers::pi);
  CHECK((euler_to_matrix(order, other) - r).norm() < 1e-12);
  CHECK((nearest_euler(order, r, other + Eigen::Vector3d::Constant(0.05)) - other).norm() < 1e-12);
  CHECK(wrap_angle_near(0.1, 6.0) == Approx(0.1 + 2 * std::numbers::pi));
}
