#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include <catch2/catch.hpp>

#include "audio/onset.h"
#include "core/error.h"
#include "synth.h"

using cadence::audio::OnsetEnvelope;
using cadence::audio::OnsetOptions;
using cadence::audio::OnsetProcessor;
using cadence::audio::onset_strength;

namespace {

// Frames that are local maxima above half the envelope's maximum.
std::vector<double> peak_times(const OnsetEnvelope& env) {
  const double mx = *std::max_element(env.values.begin(), env.values.end());
  std::vector<double> out;
  for (std::size_t i = 1; i + 1 < env.values.size(); ++i)
    if (env.values[i] > 0.5 * mx && env.values[i] >= env.values[i - 1] && env.values[i] > env.values[i + 1])
      out.push_back(env.time_s(i));
  return out;
}

}  // namespace

TEST_CASE("the frame rate is about 100 frames/s at any sample rate", "[audio][onset]") {
  for (double rate : {8000.0, 22050.0, 44100.0, 48000.0, 96000.0, 192000.0}) {
    INFO(rate);
    OnsetProcessor p(rate);
    std::vector<float> x(static_cast<std::size_t>(rate), 0.0f);
    p.push(x);
    const OnsetEnvelope env = p.finish();
    CHECK(env.frames_per_s == Approx(100.0).epsilon(0.01));
    CHECK(env.values.size() == Approx(env.frames_per_s).margin(2.0));
    CHECK(p.analysis_rate_hz() <= 32000.0);
  }
}

// Clicks in digital silence peak up to a quarter window early (see test_beats.cpp).
TEST_CASE("each click gives one envelope peak within one frame + a quarter window of it", "[audio][onset]") {
  for (double rate : {22050.0, 44100.0}) {
    INFO(rate);
    const auto beats = cadence::test::beat_grid(0.5, 9.5, {120.0});
    const auto x = cadence::test::click_track(beats, 10.0, rate);
    const OnsetEnvelope env = onset_strength(x, rate);
    const auto peaks = peak_times(env);
    REQUIRE(peaks.size() == beats.size());
    for (std::size_t i = 0; i < beats.size(); ++i) CHECK(std::abs(peaks[i] - beats[i]) <= 1.0 / env.frames_per_s + 0.25 * 0.046);
  }
}

TEST_CASE("the envelope barely depends on the recording level", "[audio][onset]") {
  const auto beats = cadence::test::beat_grid(0.5, 5.5, {100.0});
  auto loud = cadence::test::drum_pattern(beats, 6.0, 22050.0);
  auto quiet = loud;
  for (float& v : quiet) v *= 0.1f;  // -20 dB
  const OnsetEnvelope a = onset_strength(loud, 22050.0);
  const OnsetEnvelope b = onset_strength(quiet, 22050.0);
  REQUIRE(a.values.size() == b.values.size());
  double ab = 0.0, aa = 0.0, bb = 0.0;
  for (std::size_t i = 0; i < a.values.size(); ++i) {
    ab += a.values[i] * b.values[i];
    aa += a.values[i] * a.values[i];
    bb += b.values[i] * b.values[i];
  }
  CHECK(ab / std::sqrt(aa * bb) > 0.9);
}

TEST_CASE("streaming in blocks equals one push", "[audio][onset]") {
  const auto x = cadence::test::drum_pattern(cadence::test::beat_grid(0.2, 3.8, {130.0}), 4.0, 44100.0);
  const OnsetEnvelope whole = onset_strength(x, 44100.0);
  OnsetProcessor p(44100.0);
  for (std::size_t s = 0; s < x.size(); s += 1000) p.push(std::span<const float>(x).subspan(s, std::min<std::size_t>(1000, x.size() - s)));
  const OnsetEnvelope blocks = p.finish();
  REQUIRE(blocks.values.size() == whole.values.size());
  for (std::size_t i = 0; i < whole.values.size(); ++i) CHECK(blocks.values[i] == Approx(whole.values[i]).margin(1e-4));
}

TEST_CASE("tonal levels cover 60 Hz - 2 kHz per frame and follow a chord change", "[audio][onset]") {
  std::vector<float> x(22050 * 2, 0.0f);
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double t = static_cast<double>(i) / 22050.0;
    const double f = t < 1.0 ? 261.6 : 392.0;  // C4, then G4
    x[i] = static_cast<float>(0.3 * std::sin(2.0 * M_PI * f * t));
  }
  const OnsetEnvelope env = onset_strength(x, 22050.0);
  REQUIRE(env.tonal_band_count > 20);
  REQUIRE(env.tonal_levels.size() == env.values.size() * static_cast<std::size_t>(env.tonal_band_count));
  const auto loudest_band = [&](double t) {
    const auto f = static_cast<std::size_t>(t * env.frames_per_s) * static_cast<std::size_t>(env.tonal_band_count);
    return std::max_element(env.tonal_levels.begin() + static_cast<long>(f),
                            env.tonal_levels.begin() + static_cast<long>(f) + env.tonal_band_count) -
           (env.tonal_levels.begin() + static_cast<long>(f));
  };
  // A fifth up is 7 semitones: 7 bands at 12 bands per octave (the bands there are one bin wide or more,
  // so allow the bin grid's rounding).
  CHECK(loudest_band(1.5) - loudest_band(0.5) >= 5);
}

TEST_CASE("a legato melody moving by semitones gives an onset at every note change", "[audio][onset]") {
  // A phase-continuous sine at constant amplitude stepping one semitone every 0.5 s (up, then down): no
  // level change, only the pitch moves by one filterbank band, as a bowed or sung line does.
  const double rate = 22050.0;
  const double step_s = 0.5;
  const int notes = 16;
  std::vector<float> x(static_cast<std::size_t>(rate * step_s * notes));
  double phase = 0.0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    const int note = static_cast<int>(static_cast<double>(i) / rate / step_s);
    const int semitone = note % 8 < 4 ? note % 8 : 8 - note % 8;
    phase += 2.0 * std::numbers::pi * 440.0 * std::pow(2.0, semitone / 12.0) / rate;
    x[i] = static_cast<float>(0.3 * std::sin(phase));
  }
  auto flux_at_changes = [&](const OnsetOptions& o) {
    const OnsetEnvelope env = onset_strength(x, rate, o);
    // Mean flux (unnormalized: summed log10 level rises) at the note changes, the largest value within
    // +-3 frames of each; checked against the largest flux between changes.
    double at = 0.0, between = 0.0;
    for (int k = 1; k < notes; ++k) {
      const long c = std::lround(k * step_s * env.frames_per_s);
      double mx = 0.0;
      for (long j = c - 3; j <= c + 3; ++j) mx = std::max(mx, env.values[static_cast<std::size_t>(j)]);
      at += env.flux_scale * mx / (notes - 1);
      for (long j = c + 10; j < c + 40; ++j) between = std::max(between, env.flux_scale * env.values[static_cast<std::size_t>(j)]);
    }
    INFO("flux at the changes " << at << ", largest between them " << between);
    CHECK(at > 4.0 * between);
    return at;
  };
  // With the default options each change is a note onset: more flux than the confidence asks of a beat
  // (kMinBeatFlux 1), and far more than the steady tone's flicker between changes.
  CHECK(flux_at_changes(OnsetOptions{}) > 1.0);
}

TEST_CASE("silence gives an all-zero envelope", "[audio][onset]") {
  const std::vector<float> x(22050 * 2, 0.0f);
  const OnsetEnvelope env = onset_strength(x, 22050.0);
  REQUIRE_FALSE(env.values.empty());
  CHECK(*std::max_element(env.values.begin(), env.values.end()) == 0.0);
}

TEST_CASE("the bass envelope sees a kick more than a hi-hat click", "[audio][onset]") {
  std::vector<float> x(22050 * 3, 0.0f);
  cadence::test::add_click(x, 22050.0, 1.0, 0.5, 6000.0);  // high click at 1 s
  cadence::test::add_click(x, 22050.0, 2.0, 0.5, 80.0);    // bass thump at 2 s
  const OnsetEnvelope env = onset_strength(x, 22050.0);
  REQUIRE(env.low_values.size() == env.values.size());
  const auto peak = [&](const std::vector<double>& v, double t) {
    const auto c = static_cast<long>(std::lround(t * env.frames_per_s));
    return *std::max_element(v.begin() + c - 3, v.begin() + c + 4);
  };
  // Share of the bass bands in the onset: larger for the thump than for the click.
  CHECK(peak(env.low_values, 2.0) / peak(env.values, 2.0) > 2.0 * peak(env.low_values, 1.0) / peak(env.values, 1.0));
}

TEST_CASE("bad onset options and sample rates are rejected with their names", "[audio][onset]") {
  OnsetOptions o;
  o.frames_per_s = 10.0;
  REQUIRE_THROWS_WITH(OnsetProcessor(22050.0, o), Catch::Contains("frames_per_s=10"));
  o = {};
  o.max_filter_bands = 2;
  REQUIRE_THROWS_WITH(OnsetProcessor(22050.0, o), Catch::Contains("max_filter_bands=2"));
  o = {};
  o.bands_per_octave = 0;
  REQUIRE_THROWS_WITH(OnsetProcessor(22050.0, o), Catch::Contains("bands_per_octave=0"));
  REQUIRE_THROWS_WITH(OnsetProcessor(4000.0), Catch::Contains("sample_rate_hz=4000"));
}

TEST_CASE("validate_envelope names the bad field", "[audio][onset]") {
  OnsetEnvelope env{.frames_per_s = 0.0, .values = {1.0}};
  REQUIRE_THROWS_WITH(cadence::audio::validate_envelope(env), Catch::Contains("frames_per_s=0"));
  env = {.frames_per_s = 100.0, .values = {1.0, -2.0}};
  REQUIRE_THROWS_WITH(cadence::audio::validate_envelope(env), Catch::Contains("values[1]"));
  env = {.frames_per_s = 100.0, .values = {1.0, 2.0}, .low_values = {1.0}};
  REQUIRE_THROWS_WITH(cadence::audio::validate_envelope(env), Catch::Contains("low_values has 1 frames"));
  env = {.frames_per_s = 100.0, .values = {1.0, 2.0}, .tonal_band_count = 3, .tonal_levels = {1, 2, 3}};
  REQUIRE_THROWS_WITH(cadence::audio::validate_envelope(env), Catch::Contains("tonal_levels has 3 values, expected frames x tonal_band_count = 2 x 3"));
}
