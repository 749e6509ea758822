// The rhythm-pattern phase decision (audio/rhythm_pattern.h) on envelopes and patterns whose answer is
// known by construction: a bass onset on every beat and a treble onset on every off-beat.
#include <cmath>
#include <numbers>
#include <vector>

#include <catch2/catch.hpp>

#include "audio/beats.h"
#include "audio/rhythm_pattern.h"
#include "synth.h"

using cadence::audio::kGridPerBeat;
using cadence::audio::kPatternBands;
using cadence::audio::OnsetEnvelope;
using cadence::audio::RhythmPattern;

namespace {

constexpr double kFps = 100.0;

// 20 s at 100 frames/s: a bass (low band) onset at each beat, a treble (high band) onset at each
// midpoint, a weak mid-band onset at both, over a floor of 0.1 in the mid and high bands from the first
// to the last beat (silence outside); values is the sum of the bands.
OnsetEnvelope skank_envelope(const std::vector<double>& beats) {
  OnsetEnvelope e;
  e.frames_per_s = kFps;
  const std::size_t n = 2000;
  e.values.assign(n, 0.0);
  e.low_values.assign(n, 0.0);
  e.mid_values.assign(n, 0.0);
  e.high_values.assign(n, 0.0);
  for (auto f = static_cast<std::size_t>(std::lround(beats.front() * kFps)); f <= static_cast<std::size_t>(std::lround(beats.back() * kFps)); ++f)
    e.mid_values[f] = e.high_values[f] = 0.1;
  auto put = [&](std::vector<double>& band, double t, double v) { band[static_cast<std::size_t>(std::lround(t * kFps))] += v; };
  for (std::size_t i = 0; i + 1 < beats.size(); ++i) {
    const double mid = 0.5 * (beats[i] + beats[i + 1]);
    put(e.low_values, beats[i], 3.0);
    put(e.mid_values, beats[i], 0.5);
    put(e.mid_values, mid, 0.5);
    put(e.high_values, mid, 3.0);
  }
  for (std::size_t f = 0; f < n; ++f) e.values[f] = e.low_values[f] + e.mid_values[f] + e.high_values[f];
  return e;
}

// Share of beats within 30 ms of one of truth.
double share_near(const std::vector<double>& beats, const std::vector<double>& truth) {
  std::size_t hits = 0;
  for (double b : beats)
    for (double t : truth) hits += std::abs(b - t) < 0.03;
  return beats.empty() ? 0.0 : static_cast<double>(hits) / static_cast<double>(beats.size());
}

std::vector<double> beats_at(double start_s, double period_s, double end_s) {
  std::vector<double> out;
  for (double t = start_s; t < end_s; t += period_s) out.push_back(t);
  return out;
}

// A 4/4 pattern: the low band on every beat, the high band on every off-beat, nothing elsewhere.
RhythmPattern skank_pattern() {
  RhythmPattern p;
  p.beats_per_bar = 4;
  p.weight = 1.0;
  for (int pos = 0; pos < p.positions(); ++pos)
    for (int b = 0; b < kPatternBands; ++b) {
      const bool beat = pos % kGridPerBeat == 0, off = pos % kGridPerBeat == kGridPerBeat / 2;
      p.mean.push_back((b == 0 && beat) || (b == 2 && off) ? 2.0 : b == 1 && (beat || off) ? 1.0 : 0.3);
      p.variance.push_back(0.1);
    }
  return p;
}

}  // namespace

TEST_CASE("rhythm grid: four positions per beat, bands normalized by their mean", "[audio][rhythm_pattern]") {
  const auto beats = beats_at(1.0, 0.5, 19.0);
  const auto grid = cadence::audio::rhythm_grid(skank_envelope(beats), beats);
  REQUIRE(grid.positions() == kGridPerBeat * (beats.size() - 1) + 1);
  // Beat positions: the bass band far above its mean, the treble band at its floor; off-beats the reverse.
  for (std::size_t i = 0; i + 1 < beats.size(); ++i) {
    const double* on = &grid.values[kGridPerBeat * i * kPatternBands];
    const double* off = &grid.values[(kGridPerBeat * i + 2) * kPatternBands];
    CHECK(on[0] > 1.0);
    CHECK(off[0] < 0.1);
    CHECK(off[2] > 1.0);
    CHECK(on[2] < off[2] / 4.0);
  }
  SECTION("no band envelopes: no grid") {
    OnsetEnvelope bare = skank_envelope(beats);
    bare.high_values.clear();
    CHECK(cadence::audio::rhythm_grid(bare, beats).values.empty());
  }
}

TEST_CASE("bar log-likelihood is the diagonal Gaussian density of the bar", "[audio][rhythm_pattern]") {
  RhythmPattern p = skank_pattern();
  cadence::audio::RhythmGrid grid;
  grid.values = p.mean;  // a bar exactly on the means
  grid.values[0] += 0.2;  // one value 0.2 away, variance 0.1: 0.5 * 0.04 / 0.1 = 0.2 below the peak
  const double peak = -0.5 * static_cast<double>(p.mean.size()) * std::log(2.0 * std::numbers::pi * 0.1);
  CHECK(cadence::audio::bar_log_likelihood(p, grid, 0) == Approx(peak - 0.2));
}

TEST_CASE("phase score: the patterns prefer the beats on the bass, not half a beat late", "[audio][rhythm_pattern]") {
  const auto truth = beats_at(1.0, 0.5, 19.0);
  const OnsetEnvelope e = skank_envelope(truth);
  std::vector<double> late;
  for (std::size_t i = 0; i + 1 < truth.size(); ++i) late.push_back(0.5 * (truth[i] + truth[i + 1]));
  const std::vector<RhythmPattern> patterns{skank_pattern()};
  const auto right = cadence::audio::score_phase(cadence::audio::rhythm_grid(e, truth), patterns);
  const auto wrong = cadence::audio::score_phase(cadence::audio::rhythm_grid(e, late), patterns);
  CHECK(right.margin() < -1.0);
  CHECK(wrong.margin() > 1.0);
  CHECK(wrong.off_bar_share > 0.9);
  CHECK(right.off_bar_share < 0.1);
  SECTION("fewer than two bars: not scored") {
    const std::vector<double> short_beats(truth.begin(), truth.begin() + 6);
    const auto s = cadence::audio::score_phase(cadence::audio::rhythm_grid(e, short_beats), patterns);
    CHECK(s.margin() == 0.0);
  }
}

TEST_CASE("the learned patterns: 16 or 12 positions per bar, positive variances", "[audio][rhythm_pattern]") {
  const auto& patterns = cadence::audio::learned_rhythm_patterns();
  REQUIRE(!patterns.empty());
  for (const RhythmPattern& p : patterns) {
    CHECK((p.beats_per_bar == 3 || p.beats_per_bar == 4));
    REQUIRE(p.mean.size() == static_cast<std::size_t>(p.positions() * kPatternBands));
    REQUIRE(p.variance.size() == p.mean.size());
    for (double v : p.variance) CHECK(v > 0.0);
  }
}

TEST_CASE("track_beats moves beats tracked on a louder off-beat onto the bass", "[audio][rhythm_pattern]") {
  // The treble off-beats are louder in the full band, so the DP alone follows them (rhythm_phase off);
  // a pattern with the bass on the beat puts the beats back on the bass.
  const auto truth = beats_at(1.0, 60.0 / 124.0, 19.0);
  OnsetEnvelope e = skank_envelope(truth);
  for (std::size_t f = 0; f < e.values.size(); ++f) e.values[f] = 0.5 * e.low_values[f] + e.mid_values[f] + e.high_values[f];
  cadence::audio::BeatOptions off;
  off.rhythm_phase = false;
  cadence::audio::BeatOptions on;
  on.rhythm_patterns = {skank_pattern()};
  CHECK(share_near(cadence::audio::track_beats(e, off).beat_times_s, truth) < 0.1);
  const auto moved = cadence::audio::track_beats(e, on);
  CHECK(share_near(moved.beat_times_s, truth) > 0.9);
  CHECK(moved.tempo_bpm == Approx(124.0).epsilon(0.02));
  SECTION("beats already on the bass stay") {
    OnsetEnvelope right = skank_envelope(truth);
    for (std::size_t f = 0; f < right.values.size(); ++f) right.values[f] = 2.0 * right.low_values[f] + right.high_values[f];
    const auto dp_only = cadence::audio::track_beats(right, off);
    CHECK(share_near(dp_only.beat_times_s, truth) > 0.85);
    CHECK(cadence::audio::track_beats(right, on).beat_times_s == dp_only.beat_times_s);
  }
}

TEST_CASE("track_beats rejects malformed rhythm patterns, naming the pattern", "[audio][rhythm_pattern]") {
  const OnsetEnvelope e = skank_envelope(beats_at(1.0, 0.5, 19.0));
  cadence::audio::BeatOptions options;
  options.rhythm_patterns = {skank_pattern(), skank_pattern()};
  options.rhythm_patterns[1].beats_per_bar = 5;
  REQUIRE_THROWS_WITH(cadence::audio::track_beats(e, options), Catch::Contains("rhythm_patterns[1].beats_per_bar=5"));
  options.rhythm_patterns[1] = skank_pattern();
  options.rhythm_patterns[1].variance.pop_back();
  REQUIRE_THROWS_WITH(cadence::audio::track_beats(e, options), Catch::Contains("rhythm_patterns[1] has 48 means and 47 variances"));
  options.rhythm_patterns[1] = skank_pattern();
  options.rhythm_patterns[1].variance[3] = 0.0;
  REQUIRE_THROWS_WITH(cadence::audio::track_beats(e, options), Catch::Contains("rhythm_patterns[1]: value 3"));
}

TEST_CASE("the learned patterns leave the beats of a rock drum pattern where they are", "[audio][rhythm_pattern]") {
  const auto truth = cadence::test::beat_grid(0.3, 29.5, {112.0});
  const auto env = cadence::audio::onset_strength(cadence::test::drum_pattern(truth, 30.0, 22050.0), 22050.0);
  cadence::audio::BeatOptions off;
  off.rhythm_phase = false;
  const auto dp_only = cadence::audio::track_beats(env, off);
  const auto learned = cadence::audio::track_beats(env);
  REQUIRE(share_near(dp_only.beat_times_s, truth) > 0.9);
  CHECK(share_near(learned.beat_times_s, truth) > 0.9);
  CHECK(cadence::audio::score_phase(cadence::audio::rhythm_grid(env, dp_only.beat_times_s),
                                    cadence::audio::learned_rhythm_patterns()).margin() < cadence::audio::kRhythmPhaseMargin);
}
