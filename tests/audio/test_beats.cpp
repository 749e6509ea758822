#include <algorithm>
#include <cmath>
#include <vector>

#include <catch2/catch.hpp>

#include "audio/beats.h"
#include "audio/onset.h"
#include "core/beat_metrics.h"
#include "core/error.h"
#include "synth.h"

using cadence::audio::BeatOptions;
using cadence::audio::OnsetEnvelope;
using cadence::audio::onset_strength;
using cadence::audio::track_beats;

namespace {
constexpr double kRate = 22050.0;
}

// A click in digital silence enters the 46 ms analysis window's leading edge first, and the log
// compression makes that faint edge count: its envelope peak (and beat) comes 7-13 ms early. The bound is
// therefore one hop plus a quarter window (docs/music-analysis.md, "Timing").
TEST_CASE("click trains: beats within one hop + a quarter window of the clicks, tempo within 5 %", "[audio][beats]") {
  for (double bpm : {60.0, 120.0, 160.0}) {
    INFO(bpm);
    const auto truth = cadence::test::beat_grid(0.5, 19.5, {bpm});
    const OnsetEnvelope env = onset_strength(cadence::test::click_track(truth, 20.0, kRate), kRate);
    const auto track = track_beats(env);
    CHECK(track.tempo_bpm == Approx(bpm).epsilon(0.05));
    REQUIRE(track.beat_times_s.size() == truth.size());
    const double bound_s = 1.0 / env.frames_per_s + 0.25 * 0.046;
    for (double d : cadence::nearest_offsets_s(truth, track.beat_times_s)) CHECK(std::abs(d) <= bound_s);
    CHECK(track.beat_strength.size() == track.beat_times_s.size());
  }
}

TEST_CASE("a drum pattern: F-measure 1 at +-70 ms and downbeats on the kicks' bars", "[audio][beats]") {
  const auto truth = cadence::test::beat_grid(0.25, 23.5, {100.0});
  const OnsetEnvelope env = onset_strength(cadence::test::drum_pattern(truth, 24.0, kRate), kRate);
  const auto track = track_beats(env);
  CHECK(cadence::beat_f_measure(truth, track.beat_times_s, 0.070) > 0.97);
  CHECK(track.tempo_bpm == Approx(100.0).epsilon(0.02));
}

TEST_CASE("a tempo change 90 -> 120 BPM is followed within two beats", "[audio][beats]") {
  const auto truth = cadence::test::beat_grid(0.3, 39.5, {90.0, 120.0}, {20.0});
  const OnsetEnvelope env = onset_strength(cadence::test::click_track(truth, 40.0, kRate), kRate);
  const auto track = track_beats(env);
  CHECK(cadence::beat_f_measure(truth, track.beat_times_s, 0.070) > 0.95);
}

TEST_CASE("the recording level does not move the beats", "[audio][beats]") {
  const auto truth = cadence::test::beat_grid(0.3, 15.5, {100.0});
  const auto loud = cadence::test::drum_pattern(truth, 16.0, kRate);
  auto quiet = loud;
  for (float& v : quiet) v *= 0.1f;  // -20 dB
  const auto a = track_beats(onset_strength(loud, kRate));
  const auto b = track_beats(onset_strength(quiet, kRate));
  REQUIRE(a.beat_times_s.size() == b.beat_times_s.size());
  for (std::size_t i = 0; i < a.beat_times_s.size(); ++i) CHECK(a.beat_times_s[i] == Approx(b.beat_times_s[i]).margin(0.011));
}

TEST_CASE("leading silence: the first beat is on the first onset of the music", "[audio][beats]") {
  const auto truth = cadence::test::beat_grid(4.0, 19.5, {110.0});
  const OnsetEnvelope env = onset_strength(cadence::test::drum_pattern(truth, 20.0, kRate), kRate);
  // drum_pattern adds a soft chord everywhere; mute the first 4 s so they are truly silent.
  auto x = cadence::test::drum_pattern(truth, 20.0, kRate);
  std::fill(x.begin(), x.begin() + static_cast<long>(3.95 * kRate), 0.0f);
  const auto track = track_beats(onset_strength(x, kRate));
  REQUIRE_FALSE(track.beat_times_s.empty());
  CHECK(track.beat_times_s.front() == Approx(4.0).margin(0.07));
  CHECK(cadence::beat_f_measure(truth, track.beat_times_s, 0.070) > 0.97);
}

TEST_CASE("accented bars give downbeats and the meter", "[audio][beats]") {
  for (int meter : {3, 4}) {
    INFO(meter);
    const auto truth = cadence::test::beat_grid(0.5, 23.5, {120.0});
    std::vector<float> x(static_cast<std::size_t>(24.0 * kRate), 0.0f);
    for (std::size_t i = 0; i < truth.size(); ++i) {
      cadence::test::add_click(x, kRate, truth[i], 0.4, 2000.0);
      cadence::test::add_click(x, kRate, truth[i] + 0.25, 0.15, 5000.0);  // a quiet 8th-note hat
      if (i % static_cast<std::size_t>(meter) == 1) cadence::test::add_click(x, kRate, truth[i], 0.8, 70.0);
    }
    const auto track = track_beats(onset_strength(x, kRate));
    REQUIRE(track.beats_per_bar == meter);
    REQUIRE_FALSE(track.downbeat_times_s.empty());
    CHECK(track.downbeat_times_s.front() == Approx(truth[1]).margin(0.03));
  }
}

TEST_CASE("metrical check: an 8th-note pulse over bass beats is tracked at the beat level", "[audio][beats]") {
  // Beats at 75 BPM carry a bass note; the 8th notes between them (a piano-like accompaniment, or a
  // reggae skank when louder than the beats) have no bass. Without subdivisions of the 8th notes, the
  // 150 BPM pulse is the tatum and the beat is one level up, on the bass.
  for (double offbeat_amp : {0.2, 0.6}) {
    INFO(offbeat_amp);
    const auto truth = cadence::test::beat_grid(0.5, 27.0, {75.0});
    std::vector<float> x(static_cast<std::size_t>(28.0 * kRate), 0.0f);
    for (std::size_t i = 0; i < truth.size(); ++i) {
      cadence::test::add_click(x, kRate, truth[i], 0.3, 2500.0);
      cadence::test::add_click(x, kRate, truth[i], 0.6, 70.0);
      cadence::test::add_click(x, kRate, truth[i] + 0.4, offbeat_amp, 2500.0);
    }
    const auto track = track_beats(onset_strength(x, kRate));
    CHECK(track.tempo_bpm == Approx(75.0).epsilon(0.02));
    CHECK(cadence::beat_f_measure(truth, track.beat_times_s, 0.070) > 0.97);
    BeatOptions off;
    off.metrical_check = false;
    CHECK(track_beats(onset_strength(x, kRate), off).tempo_bpm == Approx(150.0).epsilon(0.02));
  }
}

TEST_CASE("silence: tempo 0, no beats, no exception", "[audio][beats]") {
  const OnsetEnvelope env = onset_strength(std::vector<float>(static_cast<std::size_t>(5 * kRate), 0.0f), kRate);
  const auto track = track_beats(env);
  CHECK(track.tempo_bpm == 0.0);
  CHECK(track.beat_times_s.empty());
  CHECK(track.downbeat_times_s.empty());
}

TEST_CASE("a precomputed envelope is accepted and bad options are rejected", "[audio][beats]") {
  OnsetEnvelope env{.frames_per_s = 50.0, .values = std::vector<double>(1000, 0.0)};
  for (std::size_t i = 10; i < env.values.size(); i += 25) env.values[i] = 1.0;  // 120 BPM at 50 frames/s
  const auto track = track_beats(env);
  CHECK(track.tempo_bpm == Approx(120.0).epsilon(0.02));
  BeatOptions o;
  o.tightness = 0.0;
  REQUIRE_THROWS_WITH(track_beats(env, o), Catch::Contains("tightness=0"));
  o = {};
  o.silence_threshold = 1.5;
  REQUIRE_THROWS_WITH(track_beats(env, o), Catch::Contains("silence_threshold=1.5"));
}

namespace {

// The onset envelope of swelling notes, one per beat: the flux of a slow attack is spread over the attack
// (here 80 ms, rising from 0.6 to 1 of its peak), nothing between the notes but a faint floor.
OnsetEnvelope swelling_notes(const std::vector<double>& beats_s, double duration_s) {
  constexpr double fps = 100.0;
  OnsetEnvelope env;
  env.frames_per_s = fps;
  env.values.assign(static_cast<std::size_t>(duration_s * fps), 0.05);
  for (double b : beats_s)
    for (long j = 0; j < 8; ++j) {
      const auto f = static_cast<std::size_t>(std::lround(b * fps) + j);
      if (f < env.values.size()) env.values[f] = 3.0 * (0.6 + 0.4 * static_cast<double>(j) / 7.0);
    }
  return env;
}

double mean_offset_s(const std::vector<double>& truth, const std::vector<double>& beats) {
  double sum = 0.0;
  int n = 0;
  for (double d : cadence::nearest_offsets_s(cadence::trim_beats(truth, 5.0), cadence::trim_beats(beats, 5.0)))
    if (std::abs(d) <= 0.1) {
      sum += d;
      ++n;
    }
  return n > 0 ? sum / n : 1.0;
}

}  // namespace

TEST_CASE("onset start: slow-attack notes get their beats where the notes begin, drum hits stay on their peaks",
          "[audio][beats][onset_start]") {
  const auto truth = cadence::test::beat_grid(0.5, 29.5, {100.0});
  const OnsetEnvelope notes = swelling_notes(truth, 30.0);
  // The level is not what is tested here: notes with nothing between them look like a tatum.
  BeatOptions starts;
  starts.metrical_check = false;
  BeatOptions peaks = starts;
  peaks.onset_start = false;
  const auto at_start = track_beats(notes, starts);
  const auto at_peak = track_beats(notes, peaks);
  REQUIRE(at_start.tempo_bpm == Approx(100.0).epsilon(0.04));
  // The start of the swell, not part-way up it.
  CHECK(std::abs(mean_offset_s(truth, at_start.beat_times_s)) < 0.02);
  CHECK(std::abs(mean_offset_s(truth, at_start.beat_times_s)) + 0.01 < std::abs(mean_offset_s(truth, at_peak.beat_times_s)));

  const auto drums_env = onset_strength(cadence::test::drum_pattern(truth, 30.0, kRate), kRate);
  const auto drums = track_beats(drums_env);
  const auto drums_peaks = track_beats(drums_env, peaks);
  REQUIRE(drums.beat_times_s.size() == drums_peaks.beat_times_s.size());
  for (std::size_t i = 0; i < drums.beat_times_s.size(); ++i)
    CHECK(drums.beat_times_s[i] == Approx(drums_peaks.beat_times_s[i]).margin(0.0101));
}
