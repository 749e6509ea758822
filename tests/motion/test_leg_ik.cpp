#include <catch2/catch.hpp>

#include <cmath>
#include <numbers>
#include <vector>

#include <Eigen/Geometry>

#include "core/error.h"
#include "motion/contacts.h"
#include "motion/fk.h"
#include "motion/leg_ik.h"
#include "synthetic_legs.h"

using namespace cadence::motion;
using cadence::test::point_of;

namespace {

// A leg bent at the knee towards +Z (forward): hip at the origin, thigh and shin about 0.45 and 0.42.
const Eigen::Vector3d kHip(0.0, 0.0, 0.0);
const Eigen::Vector3d kKnee(0.0, -0.40, 0.206);
const Eigen::Vector3d kAnkle(0.0, -0.80, 0.080);
const double kThigh = (kKnee - kHip).norm(), kShin = (kAnkle - kKnee).norm(), kLength = kThigh + kShin;
const Eigen::Vector3d kToeward(0.0, 0.0, 1.0);

// The biped with its left leg bent (hip flexed, knee bent) so the knee points forward, standing.
Motion bent_biped(int frames) {
  Motion m = cadence::test::still_clip(cadence::test::biped(), frames, 1.0 / 30.0);
  for (int f = 0; f < frames; ++f) {
    cadence::test::set_rotation(m, f, 1, Eigen::AngleAxisd(-0.4, Eigen::Vector3d::UnitX()).toRotationMatrix());
    cadence::test::set_rotation(m, f, 2, Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitX()).toRotationMatrix());
    cadence::test::set_rotation(m, f, 3, Eigen::AngleAxisd(-0.3, Eigen::Vector3d::UnitX()).toRotationMatrix());
  }
  return m;
}

PointMatrix points_of_row(const Skeleton& s, const FrameMatrix& row) {
  Motion m;
  m.skeleton = s;
  m.frame_time_s = 1.0 / 30.0;
  m.channels = row;
  return forward_kinematics(m);
}

// The interior knee angle of a solution.
double knee_angle(const Eigen::Vector3d& hip, const Eigen::Vector3d& knee, const Eigen::Vector3d& ankle) {
  return std::acos((hip - knee).normalized().dot((ankle - knee).normalized()));
}

}  // namespace

TEST_CASE("two-bone IK reaches a reachable target and keeps the bone lengths", "[motion][ik]") {
  for (const Eigen::Vector3d& target : {Eigen::Vector3d(0.05, -0.75, 0.20), Eigen::Vector3d(-0.1, -0.6, 0.0),
                                        Eigen::Vector3d(0.2, -0.7, -0.1)}) {
    CAPTURE(target.transpose());
    const TwoBoneSolution s = solve_two_bone(kHip, kKnee, kAnkle, target, kToeward);
    CHECK((s.ankle - target).norm() < 1e-9);
    CHECK(s.shortfall < 1e-9);
    CHECK((s.knee - kHip).norm() == Approx(kThigh).epsilon(1e-12));
    CHECK((s.ankle - s.knee).norm() == Approx(kShin).epsilon(1e-12));
    CHECK(s.knee_angle_rad == Approx(knee_angle(kHip, s.knee, s.ankle)).margin(1e-9));
  }
}

TEST_CASE("two-bone IK keeps the knee on the animation's side", "[motion][ik]") {
  // The animated knee points forward (+Z) of the hip-ankle line; for targets around the ankle the
  // solved knee does too, also when the target passes in front of the animated knee.
  for (double dz : {-0.15, 0.0, 0.15, 0.3})
    for (double dx : {-0.1, 0.1}) {
      const Eigen::Vector3d target = kAnkle + Eigen::Vector3d(dx, 0.05, dz);
      const TwoBoneSolution s = solve_two_bone(kHip, kKnee, kAnkle, target, kToeward);
      const Eigen::Vector3d u = (s.ankle - kHip).normalized();
      const Eigen::Vector3d bend = (s.knee - kHip) - (s.knee - kHip).dot(u) * u;
      const Eigen::Vector3d animated = (kKnee - kHip) - (kKnee - kHip).dot(u) * u;
      CAPTURE(dx, dz);
      CHECK(bend.dot(animated) > 0.0);
      CHECK(bend.norm() > 1e-3);
    }
  SECTION("a straight animated leg bends towards the toes") {
    const Eigen::Vector3d knee(0.0, -kThigh, 0.0), ankle(0.0, -kLength, 0.0);
    const TwoBoneSolution s = solve_two_bone(kHip, knee, ankle, Eigen::Vector3d(0.0, -0.7, 0.0), kToeward);
    CHECK((s.ankle - Eigen::Vector3d(0.0, -0.7, 0.0)).norm() < 1e-9);
    CHECK(s.knee.z() > 0.05);
    CHECK(std::abs(s.knee.x()) < 1e-9);
  }
}

TEST_CASE("two-bone IK never straightens the knee: reach clamped and softened", "[motion][ik]") {
  const LegIkOptions options;
  double previous_angle = 0.0, previous_reach = 0.0;
  bool first = true;
  for (double d = 0.5; d <= 1.5; d += 0.01) {
    const Eigen::Vector3d target = d * Eigen::Vector3d(0.0, -1.0, 0.1).normalized();
    const TwoBoneSolution s = solve_two_bone(kHip, kKnee, kAnkle, target, kToeward, options);
    const double reach = (s.ankle - kHip).norm();
    CAPTURE(d, reach, s.knee_angle_rad);
    CHECK(s.knee_angle_rad < std::numbers::pi);
    CHECK(reach < kLength);
    CHECK(reach >= previous_reach - 1e-12);          // monotone in the request
    CHECK(s.knee_angle_rad >= previous_angle - 1e-12);  // the knee opens continuously, never flips
    if (!first) CHECK(std::abs(reach - previous_reach) <= 0.01 + 1e-9);  // no jumps
    CHECK(s.shortfall == Approx(d - reach).margin(1e-9));
    if (d <= options.soft_start * kLength) CHECK(s.shortfall < 1e-9);
    if (d > kLength) CHECK(s.shortfall > 0.0);
    CHECK(reach <= options.max_reach * kLength);
    previous_angle = s.knee_angle_rad;
    previous_reach = reach;
    first = false;
  }
  SECTION("soft_reach is the identity below the start, C1 there and never past the limit") {
    const LegReach r = leg_reach(kThigh, kShin, 0.5, options);
    CHECK(r.start == Approx(options.soft_start * kLength));
    CHECK(r.limit == Approx(options.max_reach * kLength));
    CHECK(soft_reach(0.5, r) == 0.5);
    CHECK(soft_reach(r.start, r) == r.start);
    const double h = 1e-7;
    CHECK((soft_reach(r.start + h, r) - r.start) / h == Approx(1.0).epsilon(1e-4));
    CHECK(soft_reach(10.0, r) <= r.limit);
    CHECK(soft_reach(10.0, r) > r.limit - 1e-9);
    CHECK(soft_reach(r.start + 0.01, r) < r.start + 0.01);
  }
  SECTION("an animated leg straighter than the soft start keeps its own extension") {
    // Animated hip-to-ankle distance 0.99 L: a target there is met exactly; softening starts there.
    const double d0 = 0.99 * kLength;
    const LegReach r = leg_reach(kThigh, kShin, d0, options);
    CHECK(r.start == Approx(d0));
    CHECK(r.limit == Approx(options.max_reach * kLength));
    const LegReach straight = leg_reach(kThigh, kShin, kLength, options);
    CHECK(straight.start == Approx(kLength));
    CHECK(straight.limit == Approx(kLength));
    const double beta = std::acos((kThigh * kThigh + d0 * d0 - kShin * kShin) / (2.0 * kThigh * d0));
    const Eigen::Vector3d knee = kThigh * Eigen::Vector3d(0.0, -std::cos(beta), std::sin(beta));
    const Eigen::Vector3d ankle(0.0, -d0, 0.0);
    const TwoBoneSolution same = solve_two_bone(kHip, knee, ankle, ankle, kToeward, options);
    CHECK((same.ankle - ankle).norm() < 1e-12);
    CHECK((same.knee - knee).norm() < 1e-9);
    const TwoBoneSolution further = solve_two_bone(kHip, knee, ankle, 1.05 * ankle, kToeward, options);
    CHECK(further.ankle.norm() > d0);
    CHECK(further.ankle.norm() < options.max_reach * kLength);
  }
  SECTION("a target at the hip folds the knee no further than min_knee_angle_rad") {
    const TwoBoneSolution s = solve_two_bone(kHip, kKnee, kAnkle, Eigen::Vector3d(0.0, -0.01, 0.0), kToeward, options);
    CHECK(s.knee_angle_rad == Approx(options.min_knee_angle_rad).margin(1e-9));
    CHECK(s.shortfall > 0.0);
  }
  SECTION("options are validated") {
    LegIkOptions bad;
    bad.soft_start = 1.0;
    CHECK_THROWS_WITH(validate(bad), Catch::Contains("soft_start"));
    bad = {};
    bad.min_knee_angle_rad = -0.1;
    CHECK_THROWS_WITH(validate(bad), Catch::Contains("min_knee_angle_rad"));
  }
}

TEST_CASE("leg IK on a rig moves the ankle to the target and keeps the foot's orientation", "[motion][ik]") {
  const Motion m = bent_biped(1);
  const Skeleton& s = m.skeleton;
  const std::vector<LegChain> legs = find_legs(s);
  REQUIRE(legs.size() == 2);
  const LegChain& left = legs[0].name == "lankle" ? legs[0] : legs[1];
  check_leg(s, left);
  const PointMatrix before = forward_kinematics(m);
  const Eigen::Vector3d ankle0 = point_of(before, 0, left.ankle);
  const Eigen::Vector3d foot0 = point_of(before, 0, left.toe_point) - ankle0;
  const Eigen::Vector3d tip0 = point_of(before, 0, s.joint_count() + 0) - ankle0;  // left toe tip End Site

  for (double weight : {1.0, 0.5}) {
    CAPTURE(weight);
    FrameMatrix row = m.channels;
    const Eigen::Vector3d target = ankle0 + Eigen::Vector3d(0.06, 0.05, -0.08);
    const LegIkResult r = apply_leg_ik(s, left, target, weight, {}, row.data());
    const PointMatrix after = points_of_row(s, row);
    const Eigen::Vector3d goal = ankle0 + weight * (target - ankle0);
    CHECK((point_of(after, 0, left.ankle) - goal).norm() < 1e-9);
    CHECK(r.shortfall < 1e-9);
    // The foot moves rigidly with the ankle (its world orientation is kept).
    CHECK((point_of(after, 0, left.toe_point) - point_of(after, 0, left.ankle) - foot0).norm() < 1e-9);
    CHECK((point_of(after, 0, s.joint_count()) - point_of(after, 0, left.ankle) - tip0).norm() < 1e-9);
    // Nothing outside the leg moves.
    for (int p = 0; p < fk_point_count(s); ++p) {
      const bool in_leg = p == left.knee || p == left.ankle || p == left.toe_point || p == s.joint_count();
      if (!in_leg) CHECK((point_of(after, 0, p) - point_of(before, 0, p)).norm() < 1e-12);
    }
    // New angles stay near the old ones (no 2 pi jumps).
    CHECK((row - m.channels).cwiseAbs().maxCoeff() < 1.0);
    // The knee still bends forward (+Z is forward for this rig).
    const Eigen::Vector3d hip = point_of(after, 0, left.hip), knee = point_of(after, 0, left.knee);
    const Eigen::Vector3d u = (point_of(after, 0, left.ankle) - hip).normalized();
    CHECK(((knee - hip) - (knee - hip).dot(u) * u).z() > 0.0);
  }
  SECTION("weight 0 leaves the row exactly as it was") {
    FrameMatrix row = m.channels;
    apply_leg_ik(s, left, ankle0 + Eigen::Vector3d(0.3, 0.3, 0.3), 0.0, {}, row.data());
    CHECK(row == m.channels);
  }
  SECTION("a chain that is not a leg is refused") {
    LegChain wrong = left;
    wrong.knee = left.ankle;
    CHECK_THROWS_WITH(check_leg(s, wrong), Catch::Contains("not a chain"));
  }
}

TEST_CASE("a foot that cannot reach reports the root lift that lets it", "[motion][ik]") {
  const Motion m = bent_biped(1);
  const Skeleton& s = m.skeleton;
  const std::vector<LegChain> legs = find_legs(s);
  const LegChain& left = legs[0].name == "lankle" ? legs[0] : legs[1];
  const PointMatrix before = forward_kinematics(m);
  const Eigen::Vector3d hip = point_of(before, 0, left.hip);
  const LegIkOptions options;
  const double reach = options.soft_start * leg_length(s, left);
  // A target 25 cm below the hip's reach, straight down.
  const Eigen::Vector3d target = hip - (reach + 0.25) * Eigen::Vector3d::UnitY();
  FrameMatrix row = m.channels;
  const LegIkResult unreached = apply_leg_ik(s, left, target, 1.0, options, row.data());
  CHECK(unreached.shortfall > 0.2);
  CHECK(unreached.knee_angle_rad < std::numbers::pi);

  const double lift = root_lift_for_reach({hip}, {target}, {reach}, Axis::Y);
  CHECK(lift == Approx(-0.25).margin(1e-9));  // the root must come down 25 cm
  row = m.channels;
  row(0, 1) += lift;  // the root's Yposition channel
  const LegIkResult reached = apply_leg_ik(s, left, target, 1.0, options, row.data());
  CHECK(reached.shortfall < 1e-6);
  CHECK((point_of(points_of_row(s, row), 0, left.ankle) - target).norm() < 1e-6);

  SECTION("reachable targets need no lift; two legs share one lift") {
    CHECK(root_lift_for_reach({hip}, {hip - 0.5 * Eigen::Vector3d::UnitY()}, {reach}, Axis::Y) == 0.0);
    // One foot 10 cm too low (lifts <= -0.1 serve it), the other reachable for lifts up to +0.2.
    const Eigen::Vector3d other_hip = hip + Eigen::Vector3d(-0.2, 0.0, 0.0);
    const double two = root_lift_for_reach({hip, other_hip},
                                           {hip - (reach + 0.1) * Eigen::Vector3d::UnitY(),
                                            other_hip - (reach - 0.2) * Eigen::Vector3d::UnitY()},
                                           {reach, reach}, Axis::Y);
    CHECK(two == Approx(-0.1).margin(1e-9));
  }
  SECTION("conflicting legs get the lift with the smallest worst excess") {
    // One target 0.1 too low, the other 0.1 too high: no lift serves both; 0 balances the excess.
    const Eigen::Vector3d other_hip = hip + Eigen::Vector3d(-0.2, 0.0, 0.0);
    const double lift2 = root_lift_for_reach({hip, other_hip},
                                             {hip - (reach + 0.1) * Eigen::Vector3d::UnitY(),
                                              other_hip + (reach + 0.1) * Eigen::Vector3d::UnitY()},
                                             {reach, reach}, Axis::Y);
    CHECK(lift2 == Approx(0.0).margin(1e-6));
    CHECK_THROWS_AS(root_lift_for_reach({hip}, {}, {reach}, Axis::Y), cadence::ParameterError);
  }
}

TEST_CASE("contact weights ease in over a contact's first frames and out after its last", "[motion][ik]") {
  const std::vector<double> w = contact_weights({{10, 29}, {40, 42}}, 50, 4);
  REQUIRE(w.size() == 50);
  CHECK(w[9] == 0.0);
  CHECK(w[10] > 0.0);
  CHECK(w[10] < 0.2);
  for (int f = 10; f < 14; ++f) CHECK(w[static_cast<std::size_t>(f + 1)] > w[static_cast<std::size_t>(f)]);
  for (int f = 14; f <= 29; ++f) CHECK(w[static_cast<std::size_t>(f)] == 1.0);
  // Out over the 4 frames after the contact, mirroring the way in.
  for (int k = 0; k < 4; ++k) CHECK(w[static_cast<std::size_t>(30 + k)] == Approx(w[static_cast<std::size_t>(13 - k)]));
  CHECK(w[34] == 0.0);
  // A 3-frame contact ramps in over one frame.
  CHECK(w[40] == Approx(0.5));
  CHECK(w[41] == 1.0);
  CHECK(w[42] == 1.0);
  CHECK(w[43] > 0.5);
  CHECK(contact_weights({{0, 9}}, 10, 0) == std::vector<double>(10, 1.0));
  // Overlapping ramps keep the larger weight; ramps stop at the clip's end.
  const std::vector<double> near = contact_weights({{0, 9}, {12, 20}}, 22, 4);
  CHECK(near[10] > near[12]);
  CHECK(near[12] > 0.0);
  CHECK_THROWS_WITH(contact_weights({}, 10, -1), Catch::Contains("ease_frames"));
}

TEST_CASE("pin_feet holds a sliding planted foot within 1 cm and lowers the root when needed", "[motion][ik]") {
  // Both legs slightly bent; the root slides forward by `slide` m over frames 20-40 while both feet
  // are planted all through frames 0-59, as a blend that drags the body would make them slide. The
  // natural path: the feet do not move (the clip before the slide).
  constexpr int kFrames = 60;
  const auto sliding_clip = [](double slide) {
    Motion m = bent_biped(kFrames);
    for (int f = 0; f < kFrames; ++f) {
      for (int leg : {5, 6, 7}) m.channels.row(f).segment(3 * leg + 3, 3) = m.channels.row(f).segment(3 * (leg - 4) + 3, 3);
      const double u = std::clamp((f - 20) / 20.0, 0.0, 1.0);
      m.channels(f, 2) = slide * u * u * (3.0 - 2.0 * u);  // root Zposition
    }
    return m;
  };
  constexpr int kEase = 3;
  for (double slide : {0.10, 0.60}) {
    CAPTURE(slide);
    const Motion m = sliding_clip(slide);
    const PointMatrix before = forward_kinematics(m);
    const std::vector<LegChain> legs = find_legs(m.skeleton);
    PointMatrix held = before;
    for (int f = 0; f < kFrames; ++f) held.row(f) = before.row(0);
    std::vector<FootGoals> goals;
    for (const LegChain& leg : legs) goals.push_back(contact_goals({leg, {{0, kFrames - 1}}}, held, before, kEase));
    const PinResult pinned = pin_feet(m, goals, Axis::Y);
    const PointMatrix after = forward_kinematics(pinned.motion);
    for (const LegChain& leg : legs) {
      // Before: the ankle slides with the root; after: it stays at its goal once fully weighted.
      CHECK((point_of(before, 40, leg.ankle) - point_of(before, 20, leg.ankle)).norm() == Approx(slide).epsilon(1e-6));
      for (int f = kEase; f < kFrames; ++f) CHECK((point_of(after, f, leg.ankle) - point_of(held, f, leg.ankle)).norm() < 0.01);
    }
    CHECK(pinned.max_knee_angle_rad < std::numbers::pi);
    const double deepest = *std::min_element(pinned.root_lift.begin(), pinned.root_lift.end());
    if (slide > 0.3) {
      // 60 cm from the goal is past the bent legs' reach: the root came down.
      CHECK(deepest < -0.01);
      CHECK(pinned.max_shortfall < 0.01);
    } else {
      CHECK(deepest == 0.0);
      CHECK(pinned.max_shortfall < 1e-6);
    }
    // The root lift is smooth: per frame it moves less than half as fast as the slide at its fastest
    // (smoothstep over 20 frames: 1.5 * slide / 20 per frame).
    for (int f = 1; f < kFrames; ++f)
      CHECK(std::abs(pinned.root_lift[static_cast<std::size_t>(f)] - pinned.root_lift[static_cast<std::size_t>(f - 1)]) <
            0.5 * 1.5 * slide / 20.0);
  }
  SECTION("goals on the clip's own path leave it as it was") {
    const Motion m = sliding_clip(0.1);
    const PointMatrix own = forward_kinematics(m);
    std::vector<FootGoals> goals;
    for (const LegChain& leg : find_legs(m.skeleton)) goals.push_back(contact_goals({leg, {{5, 50}}}, own, own, kEase));
    const PinResult same = pin_feet(m, goals, Axis::Y);
    CHECK((same.motion.channels - m.channels).cwiseAbs().maxCoeff() < 1e-9);
    CHECK(*std::min_element(same.root_lift.begin(), same.root_lift.end()) == 0.0);
  }
  SECTION("goals must cover the motion") {
    const Motion m = sliding_clip(0.1);
    const PointMatrix first10 = forward_kinematics(m).topRows(10);
    FootGoals short_goals = contact_goals({find_legs(m.skeleton)[0], {}}, first10, first10, 0);
    CHECK_THROWS_WITH(pin_feet(m, {short_goals}, Axis::Y), Catch::Contains("cover 10 frames"));
    CHECK_THROWS_WITH(contact_goals({find_legs(m.skeleton)[0], {}}, first10, forward_kinematics(m), 0),
                      Catch::Contains("differ in size"));
  }
}
