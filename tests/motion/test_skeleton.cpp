#include <catch2/catch.hpp>

#include "motion/bvh.h"
#include "motion/skeleton.h"
#include "test_support.h"

using namespace cadence::motion;

namespace {

// A T-pose standing along `up`: hips with two legs (down) and a torso with arms (sideways) and a head.
Skeleton t_pose(int up, int lateral) {
  Skeleton s;
  auto add = [&](const std::string& name, int parent, Eigen::Vector3d offset) {
    s.names.push_back(name);
    s.parents.push_back(parent);
    s.offsets.push_back(offset);
    s.channels.push_back({});
  };
  const Eigen::Vector3d u = Eigen::Vector3d::Unit(up), l = Eigen::Vector3d::Unit(lateral);
  add("hips", -1, Eigen::Vector3d::Zero());
  s.channels[0] = {ChannelType::Xposition, ChannelType::Yposition, ChannelType::Zposition,
                   ChannelType::Zrotation, ChannelType::Xrotation, ChannelType::Yrotation};
  add("lleg", 0, 1.0 * l - 4.0 * u);
  add("lfoot", 1, -4.0 * u);
  add("rleg", 0, -1.0 * l - 4.0 * u);
  add("rfoot", 3, -4.0 * u);
  add("spine", 0, 3.0 * u);
  add("neck", 5, 3.0 * u);
  add("head", 6, 1.0 * u);
  add("larm", 6, 8.0 * l);   // arm span 2 * 9 > height 17
  add("lhand", 8, 1.0 * l);
  add("rarm", 6, -8.0 * l);
  add("rhand", 10, -1.0 * l);
  for (auto& c : s.channels)
    if (c.empty()) c = {ChannelType::Zrotation, ChannelType::Xrotation, ChannelType::Yrotation};
  index_channels(s);
  return s;
}

}  // namespace

TEST_CASE("channel names round trip and unknown names are rejected", "[motion][skeleton]") {
  for (int i = 0; i < 6; ++i) {
    const auto type = static_cast<ChannelType>(i);
    ChannelType parsed{};
    REQUIRE(parse_channel_type(channel_name(type), parsed));
    CHECK(parsed == type);
    CHECK(channel_axis(type) == i % 3);
    CHECK(is_rotation(type) == (i >= 3));
  }
  ChannelType unused{};
  CHECK_FALSE(parse_channel_type("Xrot", unused));
  CHECK_FALSE(parse_channel_type("xposition", unused));
}

TEST_CASE("index_channels lays out frame columns joint after joint", "[motion][skeleton]") {
  const Skeleton s = t_pose(1, 0);
  CHECK(s.channel_count() == 6 + 3 * 11);
  CHECK(s.first_channel[0] == 0);
  CHECK(s.first_channel[1] == 6);
  CHECK(s.first_channel[11] == 6 + 3 * 10);
  CHECK(s.find_joint("head") == 7);
  CHECK(s.find_joint("tail") == -1);
}

TEST_CASE("rest pose positions follow the offsets down the tree", "[motion][skeleton]") {
  const Skeleton s = t_pose(1, 0);
  const auto points = rest_points(s);
  REQUIRE(points.size() == 12);
  CHECK(points[2].isApprox(Eigen::Vector3d(1, -8, 0)));
  CHECK(points[9].isApprox(Eigen::Vector3d(9, 6, 0)));
  CHECK(rest_extent(s).isApprox(Eigen::Vector3d(18, 15, 0)));
}

TEST_CASE("up axis guess is the torso direction even when the arm span exceeds the height",
          "[motion][skeleton]") {
  CHECK(guess_up_axis(t_pose(1, 0)) == Axis::Y);
  CHECK(guess_up_axis(t_pose(2, 0)) == Axis::Z);
  CHECK(guess_up_axis(t_pose(0, 2)) == Axis::X);
  CHECK(guess_up_axis(t_pose(1, 2)) == Axis::Y);
  CHECK(rest_height(t_pose(2, 0), Axis::Z) == Approx(15.0));
  CHECK(std::string(axis_name(Axis::Z)) == "Z");
}

TEST_CASE("up axis guess of a flat or single-joint skeleton is Y", "[motion][skeleton]") {
  Skeleton s;
  s.names = {"only"};
  s.parents = {-1};
  s.offsets = {Eigen::Vector3d::Zero()};
  s.channels = {{ChannelType::Xrotation}};
  index_channels(s);
  CHECK(guess_up_axis(s) == Axis::Y);
}

TEST_CASE("the bundled CMU clip stands along Y", "[motion][skeleton]") {
  const Motion m = read_bvh(cadence::test::source_dir() / "examples" / "db" / "02_01.bvh");
  CHECK(guess_up_axis(m.skeleton) == Axis::Y);
  CHECK(rest_height(m.skeleton, Axis::Y) > 20.0);
}

TEST_CASE("torso_and_legs splits the hips' subtrees by size", "[motion][skeleton]") {
  const Skeleton s = t_pose(1, 0);
  const std::vector<int> part = torso_and_legs(s);
  CHECK(part == std::vector<int>{0, -1, -1, -1, -1, 1, 1, 1, 1, 1, 1, 1});
  CHECK(dominant_axis(Eigen::Vector3d(0.5, -2.0, 1.0)) == 1);
  CHECK(dominant_axis(Eigen::Vector3d(3.0, 3.0, 1.0)) == 1);  // ties go to Y
  CHECK(dominant_axis(Eigen::Vector3d(0.0, 1.0, -4.0)) == 2);
}
