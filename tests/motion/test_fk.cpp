#include <catch2/catch.hpp>

#include <cmath>
#include <numbers>
#include <random>
#include <string>

#include "motion/bvh.h"
#include "motion/fk.h"
#include "motion/rotation.h"
#include "test_support.h"

using namespace cadence::motion;

namespace {

Eigen::Vector3d point(const PointMatrix& p, int frame, int index) {
  return Eigen::Vector3d(p(frame, 3 * index), p(frame, 3 * index + 1), p(frame, 3 * index + 2));
}

// Root at position (10, 20, 30) with rotation order `order` at 90 degrees on every axis; one joint at
// OFFSET (1, 2, 3). The joint's world position is (10, 20, 30) + R * (1, 2, 3).
std::string order_bvh(const std::string& order) {
  std::string channels;
  for (char axis : order) channels += std::string(" ") + axis + "rotation";
  return "HIERARCHY\nROOT root\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition" + channels +
         "\n JOINT tip\n {\n  OFFSET 1 2 3\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  End Site\n  {\n"
         "   OFFSET 0 0 0\n  }\n }\n}\nMOTION\nFrames: 1\nFrame Time: 0.01\n10 20 30 90 90 90 0 0 0\n";
}

// Reference FK of frame f, joint by joint with Eigen transforms (no End Sites): each joint's world
// transform = parent's * translate(OFFSET, or its position channels) * rotate(its Euler angles).
std::vector<Eigen::Affine3d> reference_world(const Motion& m, int f) {
  const Skeleton& s = m.skeleton;
  std::vector<Eigen::Affine3d> world(static_cast<std::size_t>(s.joint_count()));
  for (int j = 0; j < s.joint_count(); ++j) {
    Eigen::Vector3d t = s.offsets[static_cast<std::size_t>(j)];
    const auto pos = position_columns(s, j);
    for (int a = 0; a < 3; ++a)
      if (pos[static_cast<std::size_t>(a)] >= 0) t[a] = m.channels(f, pos[static_cast<std::size_t>(a)]);
    const auto rot = rotation_columns(s, j);
    Eigen::Vector3d angles = Eigen::Vector3d::Zero();
    for (int a = 0; a < 3; ++a)
      if (rot[static_cast<std::size_t>(a)] >= 0) angles[a] = m.channels(f, rot[static_cast<std::size_t>(a)]);
    Eigen::Affine3d local = Eigen::Affine3d::Identity();
    local.translate(t);
    local.rotate(euler_to_matrix(joint_euler_order(s, j), angles));
    const int parent = s.parents[static_cast<std::size_t>(j)];
    world[static_cast<std::size_t>(j)] = parent < 0 ? local : world[static_cast<std::size_t>(parent)] * local;
  }
  return world;
}

}  // namespace

TEST_CASE("FK matches hand-computed positions for all six rotation orders", "[motion][fk]") {
  // By hand, applying the last listed axis first (intrinsic order), 90 degrees each:
  //   Rx90 (x,y,z) -> (x,-z,y);  Ry90 (x,y,z) -> (z,y,-x);  Rz90 (x,y,z) -> (-y,x,z).
  // XYZ: (1,2,3) -Rz-> (-2,1,3) -Ry-> (3,1,2) -Rx-> (3,-2,1)
  // XZY: -Ry-> (3,2,-1) -Rz-> (-2,3,-1) -Rx-> (-2,1,3)
  // YXZ: -Rz-> (-2,1,3) -Rx-> (-2,-3,1) -Ry-> (1,-3,2)
  // YZX: -Rx-> (1,-3,2) -Rz-> (3,1,2) -Ry-> (2,1,-3)
  // ZXY: -Ry-> (3,2,-1) -Rx-> (3,1,2) -Rz-> (-1,3,2)
  // ZYX: -Rx-> (1,-3,2) -Ry-> (2,-3,-1) -Rz-> (3,2,-1)
  const std::pair<std::string, Eigen::Vector3d> cases[] = {
      {"XYZ", {3, -2, 1}}, {"XZY", {-2, 1, 3}}, {"YXZ", {1, -3, 2}},
      {"YZX", {2, 1, -3}}, {"ZXY", {-1, 3, 2}}, {"ZYX", {3, 2, -1}}};
  for (const auto& [order, rotated] : cases) {
    INFO("order " << order);
    const Motion m = parse_bvh(order_bvh(order), order + ".bvh");
    const PointMatrix p = forward_kinematics(m);
    REQUIRE(p.cols() == 9);
    CHECK((point(p, 0, 0) - Eigen::Vector3d(10, 20, 30)).norm() < 1e-12);
    CHECK((point(p, 0, 1) - (Eigen::Vector3d(10, 20, 30) + rotated)).norm() < 1e-12);
  }
}

TEST_CASE("position channels on a non-root joint replace its OFFSET", "[motion][fk]") {
  // Root at (1, 1, 1) turned 90 degrees about Z. Arm: OFFSET (100, 100, 100) is replaced by its
  // position channels (1, 0, 0), then turned 90 degrees about X. Hand: only Yposition (2) replaces the
  // Y of its OFFSET (7, 9, 0). End Site (0, 0, 1) hangs from the hand.
  const std::string text =
      "HIERARCHY\nROOT root\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
      " JOINT arm\n {\n  OFFSET 100 100 100\n"
      "  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
      "  JOINT hand\n  {\n   OFFSET 7 9 0\n   CHANNELS 1 Yposition\n"
      "   End Site\n   {\n    OFFSET 0 0 1\n   }\n  }\n }\n}\n"
      "MOTION\nFrames: 1\nFrame Time: 0.01\n1 1 1 90 0 0 1 0 0 0 90 0 2\n";
  const Motion m = parse_bvh(text, "positions.bvh");
  const PointMatrix p = forward_kinematics(m);
  // arm = root + Rz90 (1,0,0) = (1,1,1) + (0,1,0)
  CHECK((point(p, 0, 1) - Eigen::Vector3d(1, 2, 1)).norm() < 1e-12);
  // arm's world rotation W = Rz90 Rx90; hand = arm + W (7,2,0): Rx90 -> (7,0,2), Rz90 -> (0,7,2)
  CHECK((point(p, 0, 2) - Eigen::Vector3d(1, 9, 3)).norm() < 1e-12);
  // end = hand + W (0,0,1): Rx90 -> (0,-1,0), Rz90 -> (1,0,0)
  CHECK((point(p, 0, 3) - Eigen::Vector3d(2, 9, 3)).norm() < 1e-12);
}

TEST_CASE("FK agrees with a direct product of Eigen transforms on a random pose", "[motion][fk]") {
  const Motion base = read_bvh(cadence::test::fixture("quirks.bvh"));
  Motion m = base;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> value(-3.0, 3.0);
  for (Eigen::Index i = 0; i < m.channels.size(); ++i) m.channels.data()[i] = value(rng);
  const PointMatrix p = forward_kinematics(m);
  const Skeleton& s = m.skeleton;
  for (int f = 0; f < m.frame_count(); ++f) {
    const std::vector<Eigen::Affine3d> world = reference_world(m, f);
    for (int j = 0; j < s.joint_count(); ++j)
      CHECK((point(p, f, j) - world[static_cast<std::size_t>(j)].translation()).norm() < 1e-9);
    for (std::size_t e = 0; e < s.end_sites.size(); ++e) {
      const Eigen::Vector3d expected = world[static_cast<std::size_t>(s.end_sites[e].parent)] * s.end_sites[e].offset;
      CHECK((point(p, f, s.joint_count() + static_cast<int>(e)) - expected).norm() < 1e-9);
    }
  }
}

TEST_CASE("FK options: without End Sites, and relative to the root", "[motion][fk]") {
  const Motion m = read_bvh(cadence::test::fixture("two_joint.bvh"));
  const PointMatrix all = forward_kinematics(m);
  FkOptions joints_only;
  joints_only.include_end_sites = false;
  CHECK(fk_point_count(m.skeleton, joints_only) == 2);
  CHECK(fk_point_count(m.skeleton) == 3);
  const PointMatrix joints = forward_kinematics(m, joints_only);
  REQUIRE(joints.cols() == 6);
  CHECK(joints.isApprox(all.leftCols(6)));
  FkOptions relative;
  relative.relative_to_root = true;
  const PointMatrix rel = forward_kinematics(m, relative);
  for (int f = 0; f < m.frame_count(); ++f) {
    CHECK(point(rel, f, 0).norm() == 0.0);
    for (int q = 1; q < 3; ++q) CHECK((point(rel, f, q) - (point(all, f, q) - point(all, f, 0))).norm() < 1e-12);
  }
  // The rest frame: Chest 10 above the root, the End Site 5 above it.
  CHECK((point(all, 0, 1) - Eigen::Vector3d(0, 10, 0)).norm() < 1e-12);
  CHECK((point(all, 0, 2) - Eigen::Vector3d(0, 15, 0)).norm() < 1e-12);
}

TEST_CASE("pose_points is the per-frame kernel of forward_kinematics", "[motion][fk]") {
  const Motion m = read_bvh(cadence::test::fixture("quirks.bvh"));
  const PointMatrix all = forward_kinematics(m);
  std::vector<double> out(3 * static_cast<std::size_t>(fk_point_count(m.skeleton)));
  for (int f = 0; f < m.frame_count(); ++f) {
    pose_points(m.skeleton, m.channels.row(f).data(), FkOptions{}, out.data());
    for (std::size_t i = 0; i < out.size(); ++i) CHECK(out[i] == all(f, static_cast<Eigen::Index>(i)));
  }
}

TEST_CASE("FK with clip-constant rotations (zero and non-zero) equals the per-frame kernel", "[motion][fk]") {
  // forward_kinematics takes the sin/cos of a channel that never changes once, drops a channel that
  // is always zero, and runs four frames at once; pose_points sees one frame and does none of that.
  // Both must give the same positions, and both the direct product of Eigen transforms.
  const Motion base = read_bvh(cadence::test::fixture("quirks.bvh"));
  Motion m = base;
  const int frames = 42;  // not a multiple of the four frames forward_kinematics runs at once
  m.channels.resize(frames, base.skeleton.channel_count());
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> value(-3.0, 3.0);
  for (Eigen::Index i = 0; i < m.channels.size(); ++i) m.channels.data()[i] = value(rng);
  const Skeleton& s = m.skeleton;
  const auto arm = rotation_columns(s, s.find_joint("Arm"));
  const auto leg = rotation_columns(s, s.find_joint("Leg"));
  m.channels.col(arm[0]).setConstant(0.7);   // constant, non-zero
  m.channels.col(arm[2]).setZero();          // constant zero: the identity
  m.channels.col(leg[1]).setConstant(-2.0);
  m.channels.col(leg[0]).setZero();
  m.channels.col(leg[2]).setZero();          // a joint whose rotations are all constant
  const auto root = rotation_columns(s, 0);
  m.channels.col(root[1]).setConstant(0.3);  // constant but in the last frame
  m.channels(frames - 1, root[1]) = 0.31;
  const PointMatrix p = forward_kinematics(m);
  std::vector<double> out(3 * static_cast<std::size_t>(fk_point_count(s)));
  for (int f = 0; f < frames; ++f) {
    pose_points(s, m.channels.row(f).data(), FkOptions{}, out.data());
    for (std::size_t i = 0; i < out.size(); ++i) CHECK(out[i] == p(f, static_cast<Eigen::Index>(i)));
    const std::vector<Eigen::Affine3d> world = reference_world(m, f);
    for (int j = 0; j < s.joint_count(); ++j)
      CHECK((point(p, f, j) - world[static_cast<std::size_t>(j)].translation()).norm() < 1e-12);
  }
}

TEST_CASE("FK keeps bone lengths on the bundled clips", "[motion][fk]") {
  for (const char* name : {"02_01.bvh", "131_01.bvh"}) {
    const Motion m = read_bvh(cadence::test::source_dir() / "examples" / "db" / name);
    const PointMatrix p = forward_kinematics(m);
    double worst = 0.0;
    for (int f = 0; f < m.frame_count(); ++f)
      for (int j = 1; j < m.skeleton.joint_count(); ++j) {
        const double rest = m.skeleton.offsets[static_cast<std::size_t>(j)].norm();
        if (rest == 0.0) continue;
        const double now = (point(p, f, j) - point(p, f, m.skeleton.parents[static_cast<std::size_t>(j)])).norm();
        worst = std::max(worst, std::abs(now - rest) / rest);
      }
    INFO(name);
    CHECK(worst <= 1e-6);
  }
}

TEST_CASE("world up axis follows the root rotation, rest up axis does not", "[motion][fk]") {
  // Stands along Y at rest; the root's Xrotation of 90 degrees turns Y into Z in every frame.
  const std::string text =
      "HIERARCHY\nROOT hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n"
      " JOINT lleg\n {\n  OFFSET 1 -4 0\n  CHANNELS 3 Zrotation Yrotation Xrotation\n"
      "  End Site\n  {\n   OFFSET 0 -4 0\n  }\n }\n"
      " JOINT rleg\n {\n  OFFSET -1 -4 0\n  CHANNELS 3 Zrotation Yrotation Xrotation\n"
      "  End Site\n  {\n   OFFSET 0 -4 0\n  }\n }\n"
      " JOINT spine\n {\n  OFFSET 0 3 0\n  CHANNELS 3 Zrotation Yrotation Xrotation\n"
      "  JOINT larm\n  {\n   OFFSET 9 3 0\n   CHANNELS 3 Zrotation Yrotation Xrotation\n"
      "   End Site\n   {\n    OFFSET 1 0 0\n   }\n  }\n"
      "  JOINT rarm\n  {\n   OFFSET -9 3 0\n   CHANNELS 3 Zrotation Yrotation Xrotation\n"
      "   End Site\n   {\n    OFFSET -1 0 0\n   }\n  }\n }\n}\n"
      "MOTION\nFrames: 3\nFrame Time: 0.1\n"
      "0 0 0 0 0 90 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0\n"
      "5 0 0 0 0 90 10 0 0 0 0 0 0 0 0 0 0 0 0 0 0\n"
      "9 0 0 0 0 90 0 0 0 20 0 0 0 0 0 0 0 0 0 0 0\n";
  const Motion m = parse_bvh(text, "zup.bvh");
  CHECK(guess_up_axis(m.skeleton) == Axis::Y);
  CHECK(guess_world_up_axis(m) == Axis::Z);
  Motion upright = m;
  upright.channels.col(5).setZero();
  CHECK(guess_world_up_axis(upright) == Axis::Y);
  Motion empty = m;
  empty.channels.resize(0, m.channels.cols());
  CHECK(guess_world_up_axis(empty) == Axis::Y);
  // Enough frames for the sampled frames to go through FK four at a time, and a remainder.
  Motion many = m;
  many.channels.resize(9, m.channels.cols());
  for (int f = 0; f < 9; ++f) many.channels.row(f) = m.channels.row(f % 3);
  CHECK(guess_world_up_axis(many) == Axis::Z);
  many.channels.col(5).setZero();
  CHECK(guess_world_up_axis(many) == Axis::Y);
}
