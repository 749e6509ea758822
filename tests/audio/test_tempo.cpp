#include <cmath>
#include <vector>

#include <catch2/catch.hpp>

#include "audio/onset.h"
#include "audio/tempo.h"
#include "core/error.h"
#include "synth.h"

using cadence::audio::OnsetEnvelope;
using cadence::audio::TempoOptions;
using cadence::audio::estimate_tempo;
using cadence::audio::tempo_from_beats;

namespace {

OnsetEnvelope clicks_envelope(double bpm, double duration_s = 20.0) {
  const auto beats = cadence::test::beat_grid(0.3, duration_s - 0.3, {bpm});
  return cadence::audio::onset_strength(cadence::test::click_track(beats, duration_s, 22050.0), 22050.0);
}

}  // namespace

TEST_CASE("click trains at 60, 120 and 160 BPM: tempo within 5 %", "[audio][tempo]") {
  for (double bpm : {60.0, 120.0, 160.0}) {
    INFO(bpm);
    const auto t = estimate_tempo(clicks_envelope(bpm));
    CHECK(t.tempo_bpm == Approx(bpm).epsilon(0.05));
    REQUIRE_FALSE(t.candidates.empty());
    CHECK(t.candidates.front().tempo_bpm == Approx(bpm).epsilon(0.05));
    REQUIRE_FALSE(t.curve_bpm.empty());
    CHECK(t.curve_bpm.size() == t.curve_times_s.size());
  }
}

TEST_CASE("a drum pattern at 100 BPM (8th-note hats) is not taken at 200 or 50", "[audio][tempo]") {
  const auto beats = cadence::test::beat_grid(0.2, 19.8, {100.0});
  const auto env = cadence::audio::onset_strength(cadence::test::drum_pattern(beats, 20.0, 22050.0), 22050.0);
  CHECK(estimate_tempo(env).tempo_bpm == Approx(100.0).epsilon(0.04));
}

TEST_CASE("the local tempo curve follows a change from 90 to 120 BPM", "[audio][tempo]") {
  const auto beats = cadence::test::beat_grid(0.2, 39.8, {90.0, 120.0}, {20.0});
  const auto env = cadence::audio::onset_strength(cadence::test::click_track(beats, 40.0, 22050.0), 22050.0);
  const auto t = estimate_tempo(env);
  CHECK(t.bpm_at(6.0) == Approx(90.0).epsilon(0.04));
  CHECK(t.bpm_at(34.0) == Approx(120.0).epsilon(0.04));
}

TEST_CASE("min/max BPM bound the estimate and a hint picks the metrical level", "[audio][tempo]") {
  const auto env = clicks_envelope(120.0);
  TempoOptions o;
  o.min_bpm = 40.0;
  o.max_bpm = 90.0;
  CHECK(estimate_tempo(env, o).tempo_bpm == Approx(60.0).epsilon(0.04));
  o = {};
  o.tempo_hint_bpm = 60.0;
  CHECK(estimate_tempo(env, o).tempo_bpm == Approx(60.0).epsilon(0.04));
}

TEST_CASE("silence gives tempo 0 and no curve", "[audio][tempo]") {
  const OnsetEnvelope env{.frames_per_s = 100.0, .values = std::vector<double>(2000, 0.0)};
  const auto t = estimate_tempo(env);
  CHECK(t.tempo_bpm == 0.0);
  CHECK(t.curve_bpm.empty());
  CHECK(t.bpm_at(3.0) == 0.0);
}

TEST_CASE("tempo_from_beats is exact for jittered steady beats (no quantization bias)", "[audio][tempo]") {
  std::vector<double> beats;
  for (int i = 0; i < 40; ++i) beats.push_back(0.7 + i * 0.4839 + ((i * 7919) % 11 - 5) * 0.001);
  CHECK(tempo_from_beats(beats) == Approx(60.0 / 0.4839).epsilon(0.002));
  CHECK(tempo_from_beats({1.0}) == 0.0);
  CHECK(tempo_from_beats({1.0, 1.5}) == Approx(120.0));
}

TEST_CASE("tempo_from_beats reports the tempo that covers most of the music", "[audio][tempo]") {
  const auto beats = cadence::test::beat_grid(0.0, 40.0, {80.0, 104.0}, {25.0});
  CHECK(tempo_from_beats(beats) == Approx(80.0).epsilon(0.01));
}

TEST_CASE("bad tempo options are rejected with their names", "[audio][tempo]") {
  const OnsetEnvelope env{.frames_per_s = 100.0, .values = std::vector<double>(100, 1.0)};
  TempoOptions o;
  o.min_bpm = 0.0;
  REQUIRE_THROWS_WITH(estimate_tempo(env, o), Catch::Contains("min_bpm=0"));
  o = {};
  o.max_bpm = 30.0;
  REQUIRE_THROWS_WITH(estimate_tempo(env, o), Catch::Contains("max_bpm=30"));
  o = {};
  o.tempo_hint_bpm = 500.0;
  REQUIRE_THROWS_WITH(estimate_tempo(env, o), Catch::Contains("tempo_hint_bpm=500"));
  REQUIRE_THROWS_AS(estimate_tempo(OnsetEnvelope{.frames_per_s = -1.0}), cadence::ParameterError);
}
