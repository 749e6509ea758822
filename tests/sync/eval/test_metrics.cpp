#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/error.h"
#include "sync/eval/metrics.h"

using namespace cadence;
using namespace cadence::sync;
using Catch::Matchers::Contains;

namespace {

std::vector<double> grid(double start_s, double period_s, int count, double shift_s = 0.0) {
  std::vector<double> out;
  for (int k = 0; k < count; ++k) out.push_back(start_s + k * period_s + shift_s);
  return out;
}

double gauss(double d_s, double sigma_s) { return std::exp(-d_s * d_s / (2.0 * sigma_s * sigma_s)); }

}  // namespace

TEST_CASE("offset summary skips NaN and interpolates the 95th percentile", "[sync][metrics]") {
  const OffsetSummary s = summarize_offsets({-0.01, 0.02, std::nan(""), -0.04, 0.03});
  CHECK(s.count == 4);
  CHECK(s.mean_s == Approx(0.0).margin(1e-12));
  CHECK(s.median_abs_s == Approx(0.025));
  // |offsets| sorted 0.01 0.02 0.03 0.04; position 0.95 * 3 = 2.85 -> 0.03 + 0.85 * 0.01
  CHECK(s.p95_abs_s == Approx(0.0385));
  CHECK(s.max_abs_s == Approx(0.04));
  const OffsetSummary empty = summarize_offsets({std::nan("")});
  CHECK(empty.count == 0);
  CHECK(std::isnan(empty.median_abs_s));
}

TEST_CASE("beat alignment of a motion 30 ms late on 8 of 10 beats and 200 ms off on 2", "[sync][metrics]") {
  const std::vector<double> music = grid(1.0, 0.5, 10);
  std::vector<double> motion = grid(1.0, 0.5, 10, 0.030);
  motion[3] += 0.170;  // 200 ms late
  motion[7] += 0.170;
  const BeatAlignment a = measure_beat_alignment(music, motion, {0.070, 0.050});
  CHECK(a.music_beat_count == 10);
  CHECK(a.motion_beat_count == 10);
  CHECK(a.share_matched == Approx(0.8));
  CHECK(a.f_measure == Approx(0.8));  // 8 one-to-one matches: P = R = 0.8
  REQUIRE(a.offsets_s.size() == 10);
  CHECK(a.offsets_s[0] == Approx(0.030));
  // The 200 ms-late beat 3 is 300 ms before music beat 4: its nearest motion beat is still +200 ms.
  CHECK(a.offsets_s[3] == Approx(0.200));
  CHECK(a.offsets.median_abs_s == Approx(0.030));
  const double expected = (8.0 * gauss(0.030, 0.050) + 2.0 * gauss(0.200, 0.050)) / 10.0;
  CHECK(a.score_over_music == Approx(expected));
  // Over the motion beats: 8 beats 30 ms from a music beat, 2 beats 200 ms from one.
  CHECK(a.score_over_motion == Approx(expected));
}

TEST_CASE("the two beat alignment directions differ when the motion has twice the beats", "[sync][metrics]") {
  const std::vector<double> music = grid(0.0, 1.0, 10);
  const std::vector<double> motion = grid(0.0, 0.5, 20);  // every music beat and every half beat
  const BeatAlignment a = measure_beat_alignment(music, motion, {0.070, 0.050});
  CHECK(a.score_over_music == Approx(1.0));
  CHECK(a.score_over_motion == Approx((10.0 + 10.0 * gauss(0.5, 0.050)) / 20.0));
  CHECK(a.share_matched == Approx(1.0));
  // One-to-one: 10 matches, P = 10 / 20, R = 1 -> F = 2 * 0.5 / 1.5
  CHECK(a.f_measure == Approx(2.0 / 3.0));
}

TEST_CASE("no motion beats give zero scores and NaN offsets, not an error", "[sync][metrics]") {
  const BeatAlignment a = measure_beat_alignment(grid(0.0, 0.5, 4), {});
  CHECK(a.share_matched == 0.0);
  CHECK(a.score_over_music == 0.0);
  CHECK(a.offsets_s.size() == 4);
  CHECK(std::isnan(a.offsets_s[0]));
  CHECK(a.offsets.count == 0);
}

TEST_CASE("alignment options are validated", "[sync][metrics]") {
  REQUIRE_THROWS_AS(measure_beat_alignment({1.0}, {1.0}, {0.0, 0.05}), ParameterError);
  REQUIRE_THROWS_WITH(measure_beat_alignment({1.0}, {1.0}, {0.0, 0.05}), Contains("tolerance_s"));
  REQUIRE_THROWS_WITH(measure_beat_alignment({1.0}, {1.0}, {0.07, -1.0}), Contains("sigma_s"));
}

TEST_CASE("speed range counts samples outside the band", "[sync][metrics]") {
  const SpeedRange r = measure_speed_range({0.9, 1.1, 1.3, std::nan(""), 0.8}, 0.8, 1.25);
  CHECK(r.count == 4);
  CHECK(r.min_ratio == Approx(0.8));
  CHECK(r.max_ratio == Approx(1.3));
  CHECK(r.share_outside == Approx(0.25));  // only 1.3; 0.8 sits on the edge
  const SpeedRange none = measure_speed_range({}, 0.8, 1.25);
  CHECK(none.count == 0);
  CHECK(std::isnan(none.min_ratio));
}

TEST_CASE("junction acceleration ratio finds a velocity step and divides it by the source p99",
          "[sync][metrics]") {
  // Point 0 moves along X at 1 unit/s, then at 3 units/s from frame 50: at frame 50 the second difference
  // is (3 - 1) * dt, i.e. an acceleration of 2 / dt. Point 1 accelerates uniformly at 4 units/s² along Y.
  const double dt = 0.01;
  const int frames = 101;
  motion::PointMatrix p = motion::PointMatrix::Zero(frames, 6);
  for (int f = 0; f < frames; ++f) {
    const double t = f * dt;
    p(f, 0) = f <= 50 ? t : 0.5 + 3.0 * (t - 0.5);
    p(f, 4) = 0.5 * 4.0 * t * t;
  }
  const Eigen::MatrixXd a = point_accelerations(p, dt);
  CHECK(a(50, 0) == Approx(2.0 / dt));
  CHECK(a(49, 0) == Approx(0.0).margin(1e-6));
  CHECK(a(20, 1) == Approx(4.0));
  CHECK(a(0, 1) == 0.0);  // no second difference at the ends

  // The reference: the p99 of the sources' accelerations (here those of the same points, all 4 or 0).
  std::vector<double> source_values;
  for (int f = 1; f + 1 < frames; ++f) source_values.push_back(a(f, 1));
  const double p99 = junction_reference_p99(source_values);
  CHECK(p99 == Approx(4.0));
  CHECK(junction_reference_p99({}) == 0.0);
  const JunctionAcceleration j = measure_junction_acceleration(p, dt, {0.5, 5.0}, 0.05, p99);
  REQUIRE(j.peak_per_junction.size() == 2);
  CHECK(j.peak_per_junction[0] == Approx(2.0 / dt));
  CHECK(std::isnan(j.peak_per_junction[1]));  // outside the clip
  REQUIRE(j.ratio_per_junction.size() == 2);
  CHECK(j.ratio_per_junction[0] == Approx(50.0));
  CHECK(std::isnan(j.ratio_per_junction[1]));
  CHECK(j.worst_ratio == Approx(50.0));
  CHECK(j.worst_peak == Approx(200.0));
  CHECK(j.worst_time_s == Approx(0.5));
  // Without a reference the ratios are 0, as the synthesizer's bound then checks nothing.
  CHECK(measure_junction_acceleration(p, dt, {0.5}, 0.05, 0.0).worst_ratio == 0.0);
  REQUIRE_THROWS_WITH(measure_junction_acceleration(p, dt, {0.5}, 0.0, p99), Contains("window_s"));
  REQUIRE_THROWS_WITH(point_accelerations(p, 0.0), Contains("frame_time_s"));
}

TEST_CASE("foot skate measures horizontal speed only while the foot is down", "[sync][metrics]") {
  // One foot point, Y up, body height 100 (contact below 3 units). Frames 0..99 on the floor sliding
  // along Z at `slide` units/s; frames 100..199 lifted 20 units, moving fast along X (not counted).
  const double dt = 1.0 / 60.0;
  const int frames = 200;
  for (double slide : {2.0, 20.0}) {
    motion::PointMatrix p = motion::PointMatrix::Zero(frames, 3);
    for (int f = 0; f < frames; ++f) {
      const bool down = f < 100;
      p(f, 0) = down ? 0.0 : 50.0 * (f - 100) * dt;
      p(f, 1) = down ? 0.5 : 20.5;  // the floor is the point's own low height, 0.5
      p(f, 2) = down ? slide * f * dt : slide * 99 * dt;
    }
    const FootSkate s = measure_foot_skate(p, dt, {0}, motion::Axis::Y, 100.0);
    INFO("slide " << slide);
    // Speed by central difference over ±2 frames (0.05 s at 60 fps): frames 2..197 are measured, and
    // 2..97 are down over their whole baseline. The lifted frames stay in the air even where the
    // ±1.5 s floor window sees only lifted frames: the floor is capped 15 units above the global one.
    CHECK(s.frames == 196);
    CHECK(s.contact_frames == 96);
    CHECK(s.contact_share == Approx(96.0 / 196.0));
    CHECK(s.mean_speed == Approx(slide));
    CHECK(s.p95_speed == Approx(slide));
    CHECK(s.mean_speed_heights == Approx(slide / 100.0));
    // Sliding means faster than 0.1 body heights per second = 10 units/s.
    CHECK(s.sliding_share == Approx(slide > 10.0 ? 1.0 : 0.0));
  }
}

TEST_CASE("the local floor follows a drifting floor", "[sync][metrics]") {
  // A foot planted (not moving) on a floor that rises 10 units over 20 s (0.1 body heights): with one
  // global floor most frames would count as air; the ±1.5 s local floor keeps them in contact.
  const double dt = 0.01;
  const int frames = 2001;
  motion::PointMatrix p = motion::PointMatrix::Zero(frames, 3);
  for (int f = 0; f < frames; ++f) p(f, 1) = 10.0 * f / (frames - 1.0);
  const FootSkate s = measure_foot_skate(p, dt, {0}, motion::Axis::Y, 100.0);
  CHECK(s.contact_share == Approx(1.0));
  CHECK(s.mean_speed == Approx(0.0).margin(1e-12));
  FootSkateOptions global;
  global.floor_window_s = 100.0;  // the window covers the clip: one floor
  CHECK(measure_foot_skate(p, dt, {0}, motion::Axis::Y, 100.0, global).contact_share < 0.4);
}

TEST_CASE("foot skate follows the up axis", "[sync][metrics]") {
  // Z up: a point resting at Z = 0 moving along Y at 1 unit/s is in contact and skating; along X/Y is
  // the ground plane.
  const double dt = 0.1;
  motion::PointMatrix p = motion::PointMatrix::Zero(11, 3);
  for (int f = 0; f <= 10; ++f) p(f, 1) = f * dt;
  const FootSkate z = measure_foot_skate(p, dt, {0}, motion::Axis::Z, 10.0);
  CHECK(z.contact_share == Approx(1.0));
  CHECK(z.mean_speed == Approx(1.0));
  // Taken as Y up, the same point rises 1 unit over the clip: beyond 0.3 units it is in the air.
  const FootSkate y = measure_foot_skate(p, dt, {0}, motion::Axis::Y, 10.0);
  CHECK(y.contact_share < 0.5);
}

TEST_CASE("foot skate validates its inputs", "[sync][metrics]") {
  const motion::PointMatrix p = motion::PointMatrix::Zero(5, 6);
  REQUIRE_THROWS_WITH(measure_foot_skate(p, 0.01, {2}, motion::Axis::Y, 1.0), Contains("foot point 2"));
  REQUIRE_THROWS_WITH(measure_foot_skate(p, 0.0, {0}, motion::Axis::Y, 1.0), Contains("frame_time_s"));
  REQUIRE_THROWS_WITH(measure_foot_skate(p, 0.01, {0}, motion::Axis::Y, 0.0), Contains("body_height"));
  FootSkateOptions bad;
  bad.floor_percentile = 101.0;
  REQUIRE_THROWS_WITH(measure_foot_skate(p, 0.01, {0}, motion::Axis::Y, 1.0, bad), Contains("floor_percentile"));
  const FootSkate none = measure_foot_skate(p, 0.01, {}, motion::Axis::Y, 1.0);
  CHECK(none.contact_frames == 0);
  CHECK(std::isnan(none.mean_speed));
}

TEST_CASE("foot points are the two lowest End Sites and their parents", "[sync][metrics]") {
  // hips -> (lleg -> lfoot -> toe site), (rleg -> rfoot -> toe site), (spine -> head site, hand sites)
  motion::Skeleton s;
  auto add = [&](const std::string& name, int parent, Eigen::Vector3d offset) {
    s.names.push_back(name);
    s.parents.push_back(parent);
    s.offsets.push_back(offset);
    s.channels.push_back({motion::ChannelType::Zrotation, motion::ChannelType::Xrotation,
                          motion::ChannelType::Yrotation});
    return static_cast<int>(s.names.size()) - 1;
  };
  const int hips = add("hips", -1, {0, 9, 0});
  const int lleg = add("lleg", hips, {1, 0, 0});
  const int lfoot = add("lfoot", lleg, {0, -8, 0});
  const int rleg = add("rleg", hips, {-1, 0, 0});
  const int rfoot = add("rfoot", rleg, {0, -8, 0});
  const int spine = add("spine", hips, {0, 5, 0});
  s.end_sites.push_back({spine, {0, 3, 0}});    // head, site 0
  s.end_sites.push_back({spine, {4, 0, 0}});    // hand, site 1
  s.end_sites.push_back({lfoot, {0, -1, 1}});   // left toe, site 2
  s.end_sites.push_back({rfoot, {0, -1, 1}});   // right toe, site 3
  motion::index_channels(s);
  const int joints = s.joint_count();
  const std::vector<int> feet = find_foot_points(s, motion::Axis::Y);
  // Each toe End Site, its joint and the ankle above it.
  CHECK(feet == std::vector<int>{joints + 2, lfoot, lleg, joints + 3, rfoot, rleg});
  // Taking X as up, the lowest End Site is the right toe (x = -1); the hand (x = 4) is never a foot.
  const std::vector<int> sideways = find_foot_points(s, motion::Axis::X);
  REQUIRE(sideways.size() >= 3);
  CHECK(sideways[0] == joints + 3);
  CHECK(sideways[1] == rfoot);
  CHECK(std::find(sideways.begin(), sideways.end(), joints + 1) == sideways.end());
}
