#include <catch2/catch.hpp>

#include <cmath>

#include "motion/fk.h"
#include "motion/rotation.h"
#include "sync/synth/blend.h"
#include "sync/synthetic.h"

using namespace cadence;
using namespace cadence::sync;

TEST_CASE("ground frames are right-handed for every up axis", "[sync][blend]") {
  for (motion::Axis up : {motion::Axis::X, motion::Axis::Y, motion::Axis::Z}) {
    const GroundFrame g = ground_frame(up);
    const Eigen::Quaterniond yaw(Eigen::AngleAxisd(0.5 * std::numbers::pi, Eigen::Vector3d::Unit(static_cast<int>(up))));
    REQUIRE((yaw * Eigen::Vector3d::Unit(g.a) - Eigen::Vector3d::Unit(g.b)).norm() < 1e-12);
    REQUIRE(heading_rad(g, yaw) == Approx(0.5 * std::numbers::pi));
  }
}

TEST_CASE("align_on_ground puts the root where and facing how the target is, height kept", "[sync][blend]") {
  for (motion::Axis up : {motion::Axis::Y, motion::Axis::Z}) {
    const GroundFrame g = ground_frame(up);
    const int u = static_cast<int>(up);
    const Eigen::Vector3d up_axis = Eigen::Vector3d::Unit(u);
    // A root tilted a little (pitch) and turned 40 degrees; a target turned -100 degrees elsewhere.
    const Eigen::Quaterniond from = Eigen::Quaterniond(Eigen::AngleAxisd(0.7, up_axis)) *
                                    Eigen::Quaterniond(Eigen::AngleAxisd(0.2, Eigen::Vector3d::Unit(g.a)));
    const Eigen::Quaterniond to = Eigen::Quaterniond(Eigen::AngleAxisd(-1.75, up_axis)) *
                                  Eigen::Quaterniond(Eigen::AngleAxisd(-0.1, Eigen::Vector3d::Unit(g.b)));
    Eigen::Vector3d from_p(3, 4, 5), to_p(-7, 9, 2);
    const GroundTransform t = align_on_ground(g, from_p, from, to_p, to);
    const Eigen::Vector3d moved = apply_ground(g, t, from_p);
    REQUIRE(moved[g.a] == Approx(to_p[g.a]));
    REQUIRE(moved[g.b] == Approx(to_p[g.b]));
    REQUIRE(moved[u] == Approx(from_p[u]));  // height untouched
    REQUIRE(std::remainder(heading_rad(g, apply_ground(g, t, from)) - heading_rad(g, to), 2 * std::numbers::pi) ==
            Approx(0.0).margin(1e-9));
    REQUIRE(t.translation[u] == 0.0);
  }
}

TEST_CASE("transform_track moves the root only, and the whole body rigidly", "[sync][blend]") {
  const motion::Skeleton skeleton = test::stick_skeleton("ZXY");
  const motion::Motion clip = test::swing_motion(skeleton, 0.5, 1.0, 30.0);
  std::vector<double> times;
  for (int f = 0; f < clip.frame_count(); ++f) times.push_back(f * clip.frame_time_s);
  const PoseTrack track = sample_poses(clip, times);
  const GroundFrame g = ground_frame(motion::Axis::Y);
  const GroundTransform t{0.9, Eigen::Vector3d(5, 0, -2)};
  const motion::Motion moved = poses_to_motion(skeleton, transform_track(skeleton, track, g, t), clip.frame_time_s);
  const motion::PointMatrix before = motion::forward_kinematics(clip);
  const motion::PointMatrix after = motion::forward_kinematics(moved);
  for (int f = 0; f < clip.frame_count(); ++f)
    for (int p = 0; p < before.cols() / 3; ++p) {
      const Eigen::Vector3d b(before(f, 3 * p), before(f, 3 * p + 1), before(f, 3 * p + 2));
      const Eigen::Vector3d a(after(f, 3 * p), after(f, 3 * p + 1), after(f, 3 * p + 2));
      REQUIRE((apply_ground(g, t, b) - a).norm() < 1e-9);
    }
}

TEST_CASE("blend weight is C1 smoothstep and blending is the slerp of the ends", "[sync][blend]") {
  REQUIRE(blend_weight(-1.0) == 0.0);
  REQUIRE(blend_weight(2.0) == 1.0);
  REQUIRE(blend_weight(0.5) == Approx(0.5));
  const double h = 1e-6;
  REQUIRE((blend_weight(h) - blend_weight(0.0)) / h == Approx(0.0).margin(1e-5));
  REQUIRE((blend_weight(1.0) - blend_weight(1.0 - h)) / h == Approx(0.0).margin(1e-5));

  PoseTrack a, b;
  a.positions = motion::FrameMatrix::Zero(3, 3);
  b.positions = motion::FrameMatrix::Constant(3, 3, 2.0);
  a.rotations.resize(3, 4);
  b.rotations.resize(3, 4);
  for (int f = 0; f < 3; ++f) {
    set_track_rotation(a, f, 0, Eigen::Quaterniond::Identity());
    set_track_rotation(b, f, 0, Eigen::Quaterniond(Eigen::AngleAxisd(1.2, Eigen::Vector3d::UnitY())));
  }
  const PoseTrack mix = blend_tracks(a, b, {0.0, 0.25, 1.0});
  REQUIRE(mix.positions(1, 0) == Approx(0.5));
  REQUIRE(Eigen::AngleAxisd(track_rotation(mix, 1, 0)).angle() == Approx(0.3));
  REQUIRE(Eigen::AngleAxisd(track_rotation(mix, 2, 0)).angle() == Approx(1.2));
}

TEST_CASE("pinning keeps a planted foot in place and carries the shift on", "[sync][blend]") {
  const motion::Skeleton skeleton = test::stick_skeleton("ZXY");
  motion::Motion m;
  m.skeleton = skeleton;
  m.frame_time_s = 0.1;
  m.channels = motion::FrameMatrix::Zero(10, skeleton.channel_count());
  for (int f = 0; f < 10; ++f) {
    m.channels(f, 1) = 8.0;
    m.channels(f, 2) = 0.3 * f;  // the whole body slides along +Z: both toes slide
  }
  const GroundFrame g = ground_frame(motion::Axis::Y);
  const int toe = skeleton.joint_count();  // first End Site: left toe
  std::vector<std::vector<bool>> planted(5, std::vector<bool>{true});
  const motion::Motion pinned = pin_planted_feet(m, g, {toe}, 2, 6, planted);
  const motion::PointMatrix p = motion::forward_kinematics(pinned);
  // The foot ends the window where it started it, and moves less inside it than without pinning.
  REQUIRE(p(6, 3 * toe + 2) == Approx(p(2, 3 * toe + 2)));
  for (int f = 3; f < 6; ++f) REQUIRE(std::abs(p(f, 3 * toe + 2) - p(2, 3 * toe + 2)) < 0.3 * (f - 2));
  // The correction starts and ends with zero velocity: the root's steps next to the window ends are
  // close to the unpinned step (smooth), and after the window the shift stays.
  REQUIRE(p(3, 3 * toe + 2) - p(2, 3 * toe + 2) > 0.0);
  REQUIRE(p(7, 3 * toe + 2) - p(6, 3 * toe + 2) == Approx(0.3));
  // Before the window nothing changed.
  REQUIRE(pinned.channels(1, 2) == Approx(0.3));
}
