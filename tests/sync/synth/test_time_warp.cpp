#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "core/error.h"
#include "motion/rotation.h"
#include "sync/synth/time_warp.h"
#include "sync/synthetic.h"

using namespace cadence;
using namespace cadence::sync;

TEST_CASE("time map passes through its knots and is strictly increasing", "[sync][time_warp]") {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> interval(0.3, 0.9), ratio(0.8, 1.25);
  std::vector<double> x = {0.0}, y = {1.0};
  for (int i = 0; i < 40; ++i) {
    const double dx = interval(rng);
    x.push_back(x.back() + dx);
    y.push_back(y.back() + dx * ratio(rng));
  }
  const TimeMap map = fit_time_map(x, y, 0.8, 1.25);
  for (std::size_t i = 0; i < x.size(); ++i) REQUIRE(map_time(map, x[i]) == Approx(y[i]).margin(1e-12));
  double previous = map_time(map, x.front() - 0.5);
  for (double t = x.front() - 0.499; t <= x.back() + 0.5; t += 1e-3) {
    const double v = map_time(map, t);
    REQUIRE(v > previous);
    previous = v;
  }
}

TEST_CASE("time map is C1: its derivative is continuous at the knots", "[sync][time_warp]") {
  const std::vector<double> x = {0.0, 0.5, 1.2, 1.6, 2.5};
  const std::vector<double> y = {0.0, 0.6, 1.3, 1.75, 2.6};
  const TimeMap map = fit_time_map(x, y);
  for (std::size_t i = 1; i + 1 < x.size(); ++i) {
    const double h = 1e-7;
    const double left = (map_time(map, x[i]) - map_time(map, x[i] - h)) / h;
    const double right = (map_time(map, x[i] + h) - map_time(map, x[i])) / h;
    REQUIRE(left == Approx(right).epsilon(1e-4));
    REQUIRE(map_speed(map, x[i]) == Approx(left).epsilon(1e-4));
  }
}

TEST_CASE("time map speed stays within the band when the secants allow it", "[sync][time_warp]") {
  // Secants 0.9, 1.1, 0.95, 1.15, 1.0: alternating, but each pair leaves room for a common slope.
  const std::vector<double> x = {0.0, 1.0, 2.0, 3.0, 4.0, 5.0};
  const std::vector<double> y = {0.0, 0.9, 2.0, 2.95, 4.1, 5.1};
  const TimeMap map = fit_time_map(x, y, 0.8, 1.25);
  const Eigen::Vector2d range = speed_range(map);
  REQUIRE(range[0] >= 0.8 - 1e-12);
  REQUIRE(range[1] <= 1.25 + 1e-12);
  for (double t = 0.0; t <= 5.0; t += 1e-3) {
    REQUIRE(map_speed(map, t) >= range[0] - 1e-12);
    REQUIRE(map_speed(map, t) <= range[1] + 1e-12);
  }
}

TEST_CASE("time map inverse undoes the map", "[sync][time_warp]") {
  const TimeMap map = fit_time_map({0.0, 0.6, 1.3, 2.0}, {0.2, 0.9, 1.5, 2.4});
  for (double t : {-0.3, 0.0, 0.25, 0.6, 1.0, 1.99, 2.5}) REQUIRE(invert_time(map, map_time(map, t)) == Approx(t).margin(1e-9));
}

TEST_CASE("time map rejects bad knots with a message", "[sync][time_warp]") {
  REQUIRE_THROWS_AS(fit_time_map({0.0}, {0.0}), ParameterError);
  REQUIRE_THROWS_WITH(fit_time_map({0.0, 1.0, 1.0}, {0.0, 1.0, 2.0}), Catch::Contains("target knot 2"));
  REQUIRE_THROWS_WITH(fit_time_map({0.0, 1.0, 2.0}, {0.0, 1.0, 0.5}), Catch::Contains("source knot 2"));
  REQUIRE_THROWS_WITH(fit_time_map({0.0, 1.0}, {0.0, 1.0, 2.0}), Catch::Contains("2 target knots but 3"));
}

TEST_CASE("sampling at the frame times reproduces the clip (Euler round trip)", "[sync][time_warp]") {
  for (const std::string order : {"ZXY", "XYZ", "ZYX", "YXZ"}) {
    const motion::Skeleton skeleton = test::stick_skeleton(order);
    const motion::Motion clip = test::swing_motion(skeleton, 0.5, 2.0, 60.0, 0.1, 1.0, 4.0, 1.5);
    std::vector<double> times;
    for (int f = 0; f < clip.frame_count(); ++f) times.push_back(f * clip.frame_time_s);
    const motion::Motion back = poses_to_motion(skeleton, sample_poses(clip, times), clip.frame_time_s);
    REQUIRE(back.frame_count() == clip.frame_count());
    // The root yaw reaches 3 rad: continuous angles must follow it, not wrap.
    REQUIRE((back.channels - clip.channels).cwiseAbs().maxCoeff() < 1e-9);
  }
}

TEST_CASE("sampling between frames slerps rotations and lerps positions", "[sync][time_warp]") {
  const motion::Skeleton skeleton = test::stick_skeleton("ZXY");
  motion::Motion clip;
  clip.skeleton = skeleton;
  clip.frame_time_s = 0.1;
  clip.channels = motion::FrameMatrix::Zero(2, skeleton.channel_count());
  clip.channels(1, 0) = 2.0;   // Xposition
  clip.channels(0, 4) = 0.2;   // Hips Xrotation (ZXY: Z, X, Y at columns 3, 4, 5)
  clip.channels(1, 4) = 1.4;
  const PoseTrack track = sample_poses(clip, {0.025, 0.05});
  REQUIRE(track.positions(0, 0) == Approx(0.5));
  REQUIRE(track.positions(1, 0) == Approx(1.0));
  const Eigen::Quaterniond q = track_rotation(track, 1, 0);
  const Eigen::AngleAxisd aa(q);
  REQUIRE(aa.angle() == Approx(0.8));
  REQUIRE(std::abs(aa.axis().x()) == Approx(1.0));
  // Clamped outside the clip.
  const PoseTrack outside = sample_poses(clip, {-1.0, 5.0});
  REQUIRE(outside.positions(0, 0) == Approx(0.0));
  REQUIRE(outside.positions(1, 0) == Approx(2.0));
}

TEST_CASE("warping moves known motion beats onto music beats within half a frame", "[sync][time_warp]") {
  const motion::Skeleton skeleton = test::stick_skeleton("ZXY");
  const double period = 0.55;
  const motion::Motion clip = test::swing_motion(skeleton, period, 6.0, 120.0, 0.2);
  const std::vector<double> source = test::swing_beats(period, 6.0, 0.2);
  std::vector<double> target;
  for (std::size_t i = 0; i < source.size(); ++i) target.push_back(0.3 + 0.6 * static_cast<double>(i));  // 100 BPM
  const TimeMap map = fit_time_map(target, source, 0.8, 1.25);
  const double dt = 1.0 / 120.0;
  std::vector<double> times;
  const int frames = static_cast<int>(target.back() / dt) + 1;
  for (int f = 0; f < frames; ++f) times.push_back(map_time(map, f * dt));
  const motion::Motion warped = poses_to_motion(skeleton, sample_poses(clip, times), dt);
  // The left leg's swing (Xrotation column of joint 1) peaks and dips at the beats.
  const int column = motion::rotation_columns(skeleton, 1)[1];
  for (std::size_t i = 1; i + 1 < target.size(); ++i) {
    const int f = static_cast<int>(std::lround(target[i] / dt));
    const double v = warped.channels(f, column);
    // An extremum: both neighbours are on the same side.
    REQUIRE((v - warped.channels(f - 1, column)) * (v - warped.channels(f + 1, column)) >= -1e-12);
    // Source time at the beat's output frame is within half an output frame (times the speed) of the beat.
    REQUIRE(std::abs(map_time(map, f * dt) - source[i]) <= 0.5 * dt * 1.25 + 1e-12);
  }
}

TEST_CASE("continuous_euler picks the triple nearest the previous angles", "[sync][time_warp]") {
  const motion::EulerOrder order = {2, 0, 1};
  const Eigen::Vector3d angles(3.1, 0.4, -3.0);
  const Eigen::Quaterniond q = motion::euler_to_quaternion(order, angles);
  const Eigen::Vector3d previous(3.05 + 2 * std::numbers::pi, 0.41, -3.02);
  const Eigen::Vector3d out = continuous_euler(order, q, previous);
  REQUIRE((out - previous).norm() < 0.1);
  REQUIRE(motion::euler_to_quaternion(order, out).angularDistance(q) < 1e-9);
}
