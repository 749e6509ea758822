#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include "motion/contacts.h"
#include "motion/foot_skating.h"
#include "synthetic_legs.h"

using namespace cadence::motion;

namespace {

struct FeetClip {
  PointMatrix points;
  std::vector<LegChain> legs;
  double frame_time_s = 0.0;
};

// The biped's feet (Y-up, metres): ankles 8 cm and toes 2 cm above the floor (y = 0) unless `lift` says
// otherwise; toe_speed_m_s(foot, t) moves each foot along +Z at that ground speed; the root (point 0)
// at height 0.95, moved along X by root_x(t).
template <class Speed, class Lift, class Root>
FeetClip feet_clip(double fps, double duration_s, Speed toe_speed_m_s, Lift lift, Root root_x) {
  FeetClip c;
  const Skeleton s = cadence::test::biped();
  c.legs = find_legs(s);
  c.frame_time_s = 1.0 / fps;
  const int frames = static_cast<int>(std::lround(duration_s * fps)) + 1;
  c.points = PointMatrix::Zero(frames, 3 * fk_point_count(s));
  for (std::size_t i = 0; i < c.legs.size(); ++i) {
    double z = 0.0;
    for (int f = 0; f < frames; ++f) {
      const double t = f * c.frame_time_s;
      const double up = lift(static_cast<int>(i), t);
      c.points.block<1, 3>(f, 3 * c.legs[i].ankle) << (i == 0 ? 0.1 : -0.1), 0.08 + up, z;
      c.points.block<1, 3>(f, 3 * c.legs[i].toe_point) << (i == 0 ? 0.1 : -0.1), 0.02 + up, z + 0.12;
      z += toe_speed_m_s(static_cast<int>(i), t) * c.frame_time_s;
    }
  }
  for (int f = 0; f < frames; ++f) c.points.block<1, 3>(f, 0) << root_x(f * c.frame_time_s), 0.95, 0.0;
  return c;
}

}  // namespace

TEST_CASE("skating ratio: contact frames whose toe slides faster than 0.3 m/s", "[motion][skating]") {
  const auto still_root = [](double) { return 0.0; };
  const auto on_floor = [](int, double) { return 0.0; };
  for (double fps : {30.0, 120.0}) {
    CAPTURE(fps);
    SECTION("planted feet do not skate") {
      const FeetClip c = feet_clip(fps, 2.0, [](int, double) { return 0.0; }, on_floor, still_root);
      const SkatingRatio r = measure_skating_ratio(c.points, c.frame_time_s, c.legs, Axis::Y, 1.0);
      CHECK(r.ratio == 0.0);
      CHECK(r.ground_height == Approx(0.02));
      CHECK(r.contact_frames[0] > 0);
    }
    SECTION("a foot sliding at 0.5 m/s for 1 s of 2 s skates for half its contact") {
      const FeetClip c = feet_clip(
          fps, 2.0, [](int foot, double t) { return foot == 0 && t >= 0.5 && t < 1.5 ? 0.5 : 0.0; }, on_floor,
          still_root);
      const SkatingRatio r = measure_skating_ratio(c.points, c.frame_time_s, c.legs, Axis::Y, 1.0);
      const double left = static_cast<double>(r.skating_frames[0]) / static_cast<double>(r.contact_frames[0]);
      CHECK(left == Approx(0.5).margin(2.0 / (2.0 * fps)));
      CHECK(r.skating_frames[1] == 0);
      CHECK(r.ratio == Approx(left / 2.0));
      // The per-frame states add up to the counts; the slide is marked at its middle, not before it.
      for (std::size_t leg = 0; leg < 2; ++leg) {
        REQUIRE(r.frame_state[leg].size() == static_cast<std::size_t>(c.points.rows()));
        const auto states = r.frame_state[leg];
        CHECK(static_cast<std::size_t>(std::count(states.begin(), states.end(), 2)) == r.skating_frames[leg]);
        CHECK(static_cast<std::size_t>(std::count(states.begin(), states.end(), 1) +
                                       std::count(states.begin(), states.end(), 2)) == r.contact_frames[leg]);
      }
      CHECK(r.frame_state[0][static_cast<std::size_t>(std::lround(fps))] == 2);
      CHECK(r.frame_state[0][static_cast<std::size_t>(std::lround(0.25 * fps))] == 1);
    }
    SECTION("sliding slower than the threshold is not skating") {
      const FeetClip c = feet_clip(fps, 2.0, [](int, double) { return 0.25; }, on_floor, still_root);
      CHECK(measure_skating_ratio(c.points, c.frame_time_s, c.legs, Axis::Y, 1.0).ratio == 0.0);
    }
    SECTION("a fast foot in the air is not in contact") {
      const FeetClip c = feet_clip(
          fps, 2.0, [](int foot, double t) { return foot == 0 && t >= 1.0 ? 2.0 : 0.0; },
          [](int foot, double t) { return foot == 0 && t >= 1.0 ? 0.2 : 0.0; }, still_root);
      const SkatingRatio r = measure_skating_ratio(c.points, c.frame_time_s, c.legs, Axis::Y, 1.0);
      CHECK(r.skating_frames[0] <= 1);  // at most the frame whose baseline reaches into the air
      CHECK(r.contact_frames[0] == Approx(fps).margin(1.0));
    }
  }
  SECTION("the same slide in centimetres gives the same ratio") {
    const FeetClip m = feet_clip(30.0, 2.0, [](int foot, double t) { return foot == 0 && t >= 0.5 ? 0.5 : 0.0; },
                                 [](int, double) { return 0.0; }, [](double) { return 0.0; });
    const PointMatrix cm = 100.0 * m.points;
    const SkatingRatio a = measure_skating_ratio(m.points, m.frame_time_s, m.legs, Axis::Y, 1.0);
    const SkatingRatio b = measure_skating_ratio(cm, m.frame_time_s, m.legs, Axis::Y, 0.01);
    CHECK(a.ratio > 0.3);
    CHECK(a.ratio == Approx(b.ratio));
  }
  SECTION("inputs are validated") {
    const FeetClip c = feet_clip(30.0, 1.0, [](int, double) { return 0.0; }, [](int, double) { return 0.0; },
                                 [](double) { return 0.0; });
    CHECK_THROWS_WITH(measure_skating_ratio(c.points, 0.0, c.legs, Axis::Y, 1.0), Catch::Contains("frame_time_s"));
    SkatingOptions o;
    o.toe_speed_m_s = 0.0;
    CHECK_THROWS_WITH(measure_skating_ratio(c.points, c.frame_time_s, c.legs, Axis::Y, 1.0, o),
                      Catch::Contains("toe_speed_m_s"));
  }
}

TEST_CASE("PFC: foot speeds weighted by the root's acceleration (EDGE)", "[motion][skating]") {
  // Both feet slide at 0.3 m/s (0.01 m per 1/30 s) while the root swings sinusoidally along the ground:
  // per frame 0.01 * 0.01 * |sin| (acceleration over its maximum), mean 2 / pi, times 10^4 = 2 / pi.
  constexpr double kOmega = 2.0 * std::numbers::pi;  // one swing per second
  const auto sliding = [](int, double) { return 0.3; };
  const auto on_floor = [](int, double) { return 0.0; };
  const auto swing = [](double t) { return 0.2 * std::sin(kOmega * t); };
  for (double fps : {30.0, 60.0, 120.0}) {
    CAPTURE(fps);
    const FeetClip c = feet_clip(fps, 4.0, sliding, on_floor, swing);
    CHECK(measure_pfc(c.points, c.frame_time_s, 0, c.legs, Axis::Y, 1.0) == Approx(2.0 / std::numbers::pi).epsilon(0.03));
  }
  SECTION("one planted foot gives zero, however the root moves") {
    const FeetClip c = feet_clip(30.0, 4.0, [](int foot, double) { return foot == 0 ? 0.3 : 0.0; }, on_floor, swing);
    CHECK(measure_pfc(c.points, c.frame_time_s, 0, c.legs, Axis::Y, 1.0) == 0.0);
  }
  SECTION("a root falling freely (downward acceleration only) is not weighted") {
    const FeetClip c = feet_clip(30.0, 2.0, sliding, on_floor, [](double) { return 0.0; });
    PointMatrix p = c.points;
    for (Eigen::Index f = 0; f < p.rows(); ++f) {
      const double t = static_cast<double>(f) * c.frame_time_s;
      p(f, 1) = 0.95 - 0.5 * 9.81 * t * t;
    }
    CHECK(measure_pfc(p, c.frame_time_s, 0, c.legs, Axis::Y, 1.0) == 0.0);
  }
  SECTION("two legs are needed") {
    FeetClip c = feet_clip(30.0, 1.0, sliding, on_floor, swing);
    c.legs.resize(1);
    CHECK_THROWS_WITH(measure_pfc(c.points, c.frame_time_s, 0, c.legs, Axis::Y, 1.0), Catch::Contains("two legs"));
  }
}
