// Motion beats by Short-Term PCA on synthetic point clips whose beat period is known by construction.
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <catch2/catch.hpp>

#include "core/error.h"
#include "motion/motion_beats.h"
#include "point_resample.h"

using namespace cadence;
using namespace cadence::motion;

namespace {

struct SwingClip {
  double fps = 120.0;
  double duration_s = 12.0;
  double stride_s = 1.1;        // one full swing cycle (left + right step): two beats
  double noise = 0.0;           // Gaussian noise on every coordinate, same units as the body (~1 m tall)
  double turn_period_s = 0.0;   // > 0: the body turns a full circle in this time (root orientation)
  double amplitude = 0.3;       // leg swing, metres
  double lift = 0.05;           // foot lift during the swing, metres
  unsigned seed = 1;
};

// A 12-point stick figure, root-relative: torso and head still, legs and arms swinging in antiphase
// about the hips/shoulders with the given stride, Y up, walking along Z. Swing phase: sin(2 pi t / stride),
// so the extremes (the beats) sit at t = stride / 4 + k * stride / 2.
PointMatrix swing_points(const SwingClip& c, double (*phase_of)(double) = nullptr) {
  const int n = static_cast<int>(std::lround(c.duration_s * c.fps)) + 1;
  PointMatrix p(n, 3 * 12);
  std::mt19937 rng(c.seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  for (int f = 0; f < n; ++f) {
    const double t = f / c.fps;
    const double phase = phase_of ? phase_of(t) : 2.0 * std::numbers::pi * t / c.stride_s;
    const double s = std::sin(phase);
    const double lift = c.lift * std::max(0.0, std::cos(phase));
    const double lift_r = c.lift * std::max(0.0, -std::cos(phase));
    std::vector<Eigen::Vector3d> q = {
        {0, 0, 0},          {0, 0.3, 0},          {0, 0.6, 0},           {0, 0.8, 0},  // spine, neck, head
        {0.1, -0.45, 0.5 * c.amplitude * s + 0.0}, {0.1, -0.9 + lift, c.amplitude * s},  // left knee, foot
        {-0.1, -0.45, -0.5 * c.amplitude * s},     {-0.1, -0.9 + lift_r, -c.amplitude * s},  // right
        {0.2, 0.3, -0.3 * c.amplitude * s},        {0.25, 0.05, -0.6 * c.amplitude * s},   // left elbow, hand
        {-0.2, 0.3, 0.3 * c.amplitude * s},        {-0.25, 0.05, 0.6 * c.amplitude * s}};  // right
    const double yaw = c.turn_period_s > 0 ? 2.0 * std::numbers::pi * t / c.turn_period_s : 0.0;
    const Eigen::Matrix3d r = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()).toRotationMatrix();
    for (int j = 0; j < 12; ++j) {
      const Eigen::Vector3d w = r * q[j];
      for (int a = 0; a < 3; ++a) p(f, 3 * j + a) = w[a] + c.noise * noise(rng);
    }
  }
  return p;
}

double expected_bpm(const SwingClip& c) { return 2.0 * 60.0 / c.stride_s; }

}  // namespace

TEST_CASE("beat method names round trip", "[motion][beats]") {
  for (BeatMethod m : {BeatMethod::stpca, BeatMethod::global_pca, BeatMethod::velocity}) {
    BeatMethod parsed = BeatMethod::stpca;
    REQUIRE(parse_beat_method(beat_method_name(m), parsed));
    CHECK(parsed == m);
  }
  BeatMethod unused;
  CHECK_FALSE(parse_beat_method("pca", unused));
}

TEST_CASE("motion beat options are validated with the field named", "[motion][beats]") {
  const PointMatrix p = swing_points({});
  MotionBeatOptions o;
  o.window_s = -0.5;  // 0 is the automatic window
  REQUIRE_THROWS_AS(detect_motion_beats_from_points(p, 1.0 / 120, o), ParameterError);
  REQUIRE_THROWS_WITH(detect_motion_beats_from_points(p, 1.0 / 120, o), Catch::Contains("window_s"));
  o = {};
  o.max_component = 0;
  REQUIRE_THROWS_WITH(detect_motion_beats_from_points(p, 1.0 / 120, o), Catch::Contains("max_component"));
  o = {};
  o.min_tempo_bpm = 200;
  o.max_tempo_bpm = 100;
  REQUIRE_THROWS_WITH(detect_motion_beats_from_points(p, 1.0 / 120, o), Catch::Contains("tempo range"));
  o = {};
  o.hysteresis = -1;
  REQUIRE_THROWS_WITH(detect_motion_beats_from_points(p, 1.0 / 120, o), Catch::Contains("hysteresis"));
  o = {};
  o.section_s = 1;
  REQUIRE_THROWS_WITH(detect_motion_beats_from_points(p, 1.0 / 120, o), Catch::Contains("section_s"));
  REQUIRE_THROWS_WITH(detect_motion_beats_from_points(p, 0.0, {}), Catch::Contains("frame_time_s"));
  PointMatrix bad = p;
  bad(3, 4) = std::nan("");
  REQUIRE_THROWS_WITH(detect_motion_beats_from_points(bad, 1.0 / 120, {}), Catch::Contains("NaN"));
  bad = p;
  bad(p.rows() - 1, p.cols() - 1) = -std::numeric_limits<double>::infinity();
  REQUIRE_THROWS_WITH(detect_motion_beats_from_points(bad, 1.0 / 120, {}), Catch::Contains("Inf"));
}

TEST_CASE("a still clip and a too short clip have no beats", "[motion][beats]") {
  SwingClip c;
  c.amplitude = 0.0;
  c.lift = 0.0;
  const MotionBeats still = detect_motion_beats_from_points(swing_points(c), 1.0 / c.fps);
  CHECK(still.tempo_bpm == 0.0);
  CHECK(still.beat_frames.empty());
  CHECK(still.coarse_beat_frames.empty());
  CHECK(still.confidence == 0.0);
  CHECK(still.curve.size() == swing_points(c).rows());
  const PointMatrix two = swing_points({}).topRows(2);
  const MotionBeats tiny = detect_motion_beats_from_points(two, 1.0 / 120);
  CHECK(tiny.beat_frames.empty());
  CHECK(tiny.curve.size() == 2);
}

TEST_CASE("regularization recovers a grid from jittered, gappy beats", "[motion][beats]") {
  std::mt19937 rng(7);
  std::normal_distribution<double> jitter(0.0, 0.01);
  const double period = 0.55;
  std::vector<double> times;
  for (int k = 0; k < 30; ++k) {
    if (k == 7 || k == 19) continue;  // missed beats
    times.push_back(0.3 + k * period + jitter(rng));
    if (k == 11) times.push_back(0.3 + k * period + 0.2);  // an extra extremum
  }
  std::sort(times.begin(), times.end());
  const BeatGrid grid = regularize_beats(times, false, 30, 300);
  CHECK(grid.period_s == Approx(period).epsilon(0.01));
  CHECK(grid.inliers.size() == 28);
  CHECK(grid.confidence > 0.8);
  // Alternating intervals (peak->nadir 0.4 TB, nadir->peak 0.6 TB... of a two-beat cycle) keep TB.
  std::vector<double> asym;
  for (int k = 0; k < 20; ++k) {
    asym.push_back(k * 2 * period);
    asym.push_back(k * 2 * period + 0.8 * period);
  }
  CHECK(regularize_beats(asym, true, 30, 300).period_s == Approx(period).epsilon(0.02));
  // Random times: a low confidence.
  std::uniform_real_distribution<double> uniform(0.0, 20.0);
  std::vector<double> noise(40);
  for (double& t : noise) t = uniform(rng);
  std::sort(noise.begin(), noise.end());
  CHECK(regularize_beats(noise, false, 30, 300).confidence < 0.6);
  CHECK(regularize_beats({1.0}, false, 30, 300).period_s == 0.0);
}

TEST_CASE("beat tracking keeps the beats that follow the tempo and drops extra extrema", "[motion][beats]") {
  std::mt19937 rng(11);
  std::normal_distribution<double> jitter(0.0, 0.015);
  // 40 beats whose tempo drifts by 10 % over the clip (a rigid grid loses the phase), one missed beat,
  // two extra extrema 0.25 TB after a beat, and a pause of 5 TB after beat 25.
  std::vector<double> times, on_tempo;
  std::vector<bool> extra;
  double t = 0.5;
  for (int k = 0; k < 40; ++k) {
    const double tb = 0.5 * (1.0 + 0.1 * k / 39.0);
    if (k != 9) {
      on_tempo.push_back(t + jitter(rng));
      times.push_back(on_tempo.back());
      extra.push_back(false);
    }
    if (k == 14 || k == 30) {
      times.push_back(t + 0.25 * tb);
      extra.push_back(true);
    }
    t += k == 25 ? 5.0 * tb : tb;
  }
  const std::vector<double> periods(times.size(), 0.525);  // the mean TB, as the histogram would give
  const std::vector<int> kept = track_beats(times, periods);
  int kept_on = 0, kept_extra = 0;
  for (int i : kept) (extra[static_cast<std::size_t>(i)] ? kept_extra : kept_on) += 1;
  CHECK(kept_on == static_cast<int>(on_tempo.size()));  // all 39, across the missed beat and the pause
  CHECK(kept_extra == 0);
  CHECK(std::is_sorted(kept.begin(), kept.end()));
  // A rigid grid at the same period keeps fewer of them: the drift moves the phase by 0.5 TB.
  const BeatGrid grid = regularize_beats(on_tempo, false, 30, 300);
  CHECK(static_cast<int>(grid.inliers.size()) < kept_on);
  CHECK(track_beats({}, {}).empty());
  CHECK_THROWS_AS(track_beats({1.0, 2.0}, {0.5}), ParameterError);
}

TEST_CASE("swinging limbs: tempo within 2 % at several fps, with noise and a turning root", "[motion][beats]") {
  for (double fps : {30.0, 60.0, 120.0}) {
    for (double stride : {0.8, 1.1, 1.5}) {
      for (double turn : {0.0, 6.0}) {
        SwingClip c;
        c.fps = fps;
        c.stride_s = stride;
        c.noise = 0.005;
        c.turn_period_s = turn;
        c.seed = static_cast<unsigned>(fps + 10 * stride);
        const MotionBeats b = detect_motion_beats_from_points(swing_points(c), 1.0 / fps);
        INFO("fps " << fps << " stride " << stride << " turn " << turn << " tempo " << b.tempo_bpm);
        CHECK(b.tempo_bpm == Approx(expected_bpm(c)).epsilon(0.02));
        CHECK(b.component == 1);
        CHECK(b.confidence > 0.8);
        // The beats are the swing extremes, t = stride/4 + k * stride/2, within a frame + 10 ms.
        const double half = stride / 2.0;
        int on_extreme = 0;
        for (double t : b.beat_times_s) {
          const double k = std::round((t - stride / 4.0) / half);
          if (std::abs(t - stride / 4.0 - k * half) <= 1.0 / fps + 0.01) ++on_extreme;
        }
        CHECK(on_extreme >= 0.95 * static_cast<double>(b.beat_times_s.size()));
        CHECK(b.beat_times_s.size() >= 0.9 * c.duration_s / half - 1);
        REQUIRE(b.beat_frames.size() == b.beat_times_s.size());
        CHECK(b.energy_per_beat.size() + 1 == b.beat_frames.size());
        CHECK(std::is_sorted(b.beat_frames.begin(), b.beat_frames.end()));
      }
    }
  }
}

TEST_CASE("the sliding window does not fake 60 / window BPM", "[motion][beats]") {
  // A stride whose beat period differs from the window: the tempo must follow the motion, not the
  // window, for windows of 0.25, 0.5 and 1 s.
  SwingClip c;
  c.stride_s = 1.3;
  c.noise = 0.003;
  for (double window : {0.25, 0.5, 1.0}) {
    MotionBeatOptions o;
    o.window_s = window;
    const MotionBeats b = detect_motion_beats_from_points(swing_points(c), 1.0 / c.fps, o);
    INFO("window " << window);
    CHECK(b.tempo_bpm == Approx(expected_bpm(c)).epsilon(0.02));
    CHECK(std::abs(b.tempo_bpm - 60.0 / window) > 5.0);
  }
}

TEST_CASE("baselines: global PCA and kinetic-velocity minima find the same tempo on a straight walk",
          "[motion][beats]") {
  SwingClip c;
  c.fps = 60;
  c.noise = 0.002;
  for (BeatMethod m : {BeatMethod::global_pca, BeatMethod::velocity}) {
    MotionBeatOptions o;
    o.method = m;
    const MotionBeats b = detect_motion_beats_from_points(swing_points(c), 1.0 / c.fps, o);
    INFO(beat_method_name(m));
    CHECK(b.method == m);
    CHECK(b.tempo_bpm == Approx(expected_bpm(c)).epsilon(0.02));
    CHECK(b.component == (m == BeatMethod::velocity ? 0 : 1));
  }
}

TEST_CASE("a root turning in a circle: ST-PCA keeps the beat where global PCA loses it", "[motion][beats]") {
  // The paper's Fig. 3 (38_03, running on a circle): root-relative positions keep the root orientation,
  // so the swing direction turns with the body and no single global direction follows it.
  SwingClip c;
  c.turn_period_s = 4.0;
  c.duration_s = 16.0;
  c.noise = 0.002;
  const PointMatrix p = swing_points(c);
  const MotionBeats st = detect_motion_beats_from_points(p, 1.0 / c.fps);
  MotionBeatOptions g;
  g.method = BeatMethod::global_pca;
  g.max_component = 1;
  const MotionBeats global = detect_motion_beats_from_points(p, 1.0 / c.fps, g);
  CHECK(st.tempo_bpm == Approx(expected_bpm(c)).epsilon(0.02));
  CHECK(st.confidence > 0.9);
  CHECK(st.beat_frames.size() > global.beat_frames.size());
}

TEST_CASE("component choice: the beat in PC2 when a large irregular motion dominates PC1", "[motion][beats]") {
  // Charleston 93_06 in the paper: body motion with more variance than the legs but no beat.
  SwingClip c;
  c.duration_s = 16.0;
  c.amplitude = 0.15;
  PointMatrix p = swing_points(c);
  std::mt19937 rng(3);
  std::normal_distribution<double> step(0.0, 1.0);
  // A smooth random sway of the upper body (points 1-3, 8-11) along X, larger than the leg swing.
  const int n = static_cast<int>(p.rows());
  std::vector<double> sway(n, 0.0);
  double velocity = 0.0;
  for (int f = 1; f < n; ++f) {
    velocity = 0.995 * velocity + 0.004 * step(rng);
    sway[f] = 0.998 * sway[f - 1] + velocity;
  }
  for (int f = 0; f < n; ++f)
    for (int j : {1, 2, 3, 8, 9, 10, 11}) p(f, 3 * j) += 2.0 * sway[f] * (j == 3 ? 1.5 : 1.0);
  const MotionBeats b = detect_motion_beats_from_points(p, 1.0 / c.fps);
  INFO("component " << b.component << " tempo " << b.tempo_bpm << " confidence " << b.confidence);
  CHECK(b.component >= 2);
  CHECK(b.tempo_bpm == Approx(expected_bpm(c)).epsilon(0.02));
  MotionBeatOptions pc1;
  pc1.component = 1;
  const MotionBeats forced = detect_motion_beats_from_points(p, 1.0 / c.fps, pc1);
  CHECK(forced.component == 1);
  CHECK(forced.confidence < b.confidence);
}

TEST_CASE("speed equivariance: a clip played 0.8x / 1.25x has its tempo scaled alike", "[motion][beats]") {
  SwingClip c;
  c.noise = 0.003;
  const PointMatrix p = swing_points(c);
  const MotionBeats original = detect_motion_beats_from_points(p, 1.0 / c.fps);
  const double base = original.tempo_bpm;
  REQUIRE(base == Approx(expected_bpm(c)).epsilon(0.02));
  for (double factor : {0.8, 1.25}) {
    const MotionBeats b = detect_motion_beats_from_points(test::resample_speed(p, factor), 1.0 / c.fps);
    CHECK(b.tempo_bpm == Approx(base * factor).epsilon(0.02));
  }
  // The automatic window is about one stride (the swing's period; 1.1 s here) and follows the speed:
  // the detector works in the motion's own time unit. (Without noise: the resampling's interpolation
  // averages noise away, which lengthens the window of a noisy clip by ~3 % at 1.25x.)
  SwingClip clean;
  const PointMatrix q = swing_points(clean);
  const double window = detect_motion_beats_from_points(q, 1.0 / clean.fps).window_s;
  CHECK(window == Approx(clean.stride_s).epsilon(0.15));
  for (double factor : {0.8, 1.25})
    CHECK(detect_motion_beats_from_points(test::resample_speed(q, factor), 1.0 / clean.fps).window_s ==
          Approx(window / factor).epsilon(0.01));
  MotionBeatOptions fixed;
  fixed.window_s = 0.5;
  CHECK(detect_motion_beats_from_points(p, 1.0 / c.fps, fixed).window_s == 0.5);
}

TEST_CASE("the automatic window is local: each part of a clip gets its own mean period", "[motion][beats]") {
  // 12 s at a 1.5 s stride, then 12 s at 0.75 s: the window halves with the stride, and the second
  // part's window does not depend on the first part being there.
  SwingClip slow, fast;
  slow.duration_s = fast.duration_s = 12.0;
  slow.stride_s = 1.5;
  fast.stride_s = 0.75;
  const PointMatrix a = swing_points(slow), b = swing_points(fast);
  PointMatrix both(a.rows() + b.rows(), a.cols());
  both << a, b.rowwise() + (a.row(a.rows() - 1) - b.row(0));
  const double w_slow = detect_motion_beats_from_points(a, 1.0 / slow.fps).window_s;
  const double w_fast = detect_motion_beats_from_points(b, 1.0 / fast.fps).window_s;
  CHECK(w_slow == Approx(2.0 * w_fast).epsilon(0.05));
  // In the joined clip, each part away from the junction has its own window (a whole-clip mean period
  // would give both parts one window between the two).
  const MotionBeats joined = detect_motion_beats_from_points(both, 1.0 / slow.fps);
  REQUIRE(joined.frame_windows_s.size() == both.rows());
  const Eigen::Index n = a.rows();
  CHECK(joined.frame_windows_s.segment(n / 4, n / 2).mean() == Approx(w_slow).epsilon(0.05));
  CHECK(joined.frame_windows_s.segment(n + n / 4, n / 2).mean() == Approx(w_fast).epsilon(0.05));
  CHECK(joined.window_s == Approx(joined.frame_windows_s.mean()).epsilon(0.3));
  // Consecutive windows differ by at most two frames (the sliding window's ends never move back).
  CHECK((joined.frame_windows_s.tail(both.rows() - 1) - joined.frame_windows_s.head(both.rows() - 1)).cwiseAbs().maxCoeff() <=
        2.0 / slow.fps + 1e-12);
}

TEST_CASE("section tempi follow a tempo change", "[motion][beats]") {
  // 15 s at a 1.2 s stride (100 BPM), then 15 s at 0.923 s (130 BPM), phase continuous.
  SwingClip c;
  c.duration_s = 30.0;
  c.fps = 60;
  const PointMatrix p = swing_points(c, [](double t) {
    const double f1 = 1.0 / 1.2, f2 = 130.0 / 120.0;
    return 2.0 * std::numbers::pi * (t < 15.0 ? f1 * t : f1 * 15.0 + f2 * (t - 15.0));
  });
  const MotionBeats b = detect_motion_beats_from_points(p, 1.0 / c.fps);
  REQUIRE(b.sections.size() == 2);
  CHECK(b.sections[0].start_s == 0.0);
  CHECK(b.sections[1].end_s == Approx(30.0));
  CHECK(b.sections[0].end_s == b.sections[1].start_s);
  CHECK(b.sections[0].tempo_bpm == Approx(100.0).epsilon(0.03));
  CHECK(b.sections[1].tempo_bpm == Approx(130.0).epsilon(0.03));
  // The beats of both halves are kept (each agrees with its own section's grid).
  CHECK(b.beat_frames.size() >= 0.9 * (15.0 / 0.6 + 15.0 / (60.0 / 130.0)) - 2);
}

TEST_CASE("energy per beat is the mean kinetic energy between beats", "[motion][beats]") {
  SwingClip small, large;
  large.amplitude = 2.0 * small.amplitude;
  const MotionBeats a = detect_motion_beats_from_points(swing_points(small), 1.0 / 120);
  const MotionBeats b = detect_motion_beats_from_points(swing_points(large), 1.0 / 120);
  REQUIRE(a.energy_per_beat.size() > 5);
  REQUIRE(b.energy_per_beat.size() > 5);
  double ea = 0, eb = 0;
  for (double e : a.energy_per_beat) ea += e / a.energy_per_beat.size();
  for (double e : b.energy_per_beat) eb += e / b.energy_per_beat.size();
  CHECK(ea > 0.0);
  // Kinetic energy ~ amplitude^2 for the swing part (the foot lift does not scale).
  CHECK(eb / ea == Approx(4.0).epsilon(0.15));
}

TEST_CASE("global PCA curve matches a double-precision PCA (the single-precision basis is exact enough)",
          "[motion][beats]") {
  SwingClip c;
  c.fps = 120;
  c.noise = 0.002;
  PointMatrix p = swing_points(c);
  // Far from the origin, as file units often are: the mean is removed before the single-precision part.
  p.array() += 250.0;
  MotionBeatOptions o;
  o.method = BeatMethod::global_pca;
  o.component = 1;
  const MotionBeats b = detect_motion_beats_from_points(p, 1.0 / c.fps, o);
  // Reference in double: PC1 coordinates of the centred points.
  const Eigen::MatrixXd centred = p.rowwise() - p.colwise().mean();
  const Eigen::MatrixXd cov = centred.transpose() * centred / static_cast<double>(p.rows());
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(cov);
  const Eigen::VectorXd reference = centred * es.eigenvectors().col(cov.cols() - 1);
  REQUIRE(b.curve.size() == reference.size());
  const double sign = b.curve.dot(reference) < 0.0 ? -1.0 : 1.0;
  const double error = (sign * b.curve - reference).cwiseAbs().maxCoeff();
  const double range = reference.maxCoeff() - reference.minCoeff();
  REQUIRE(range > 0.0);
  CHECK(error <= 1e-4 * range);
}
