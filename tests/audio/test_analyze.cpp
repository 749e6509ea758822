#include <algorithm>
#include <cmath>
#include <fstream>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "audio/analyze.h"
#include "audio/audio_file.h"
#include "core/beat_metrics.h"
#include "core/error.h"
#include "synth.h"
#include "test_support.h"

using cadence::audio::analyze_music;
using cadence::audio::analyze_samples;

TEST_CASE("analyze_music on a stereo 44.1 kHz WAV: tempo, beats, strength, waveform", "[audio][analyze]") {
  cadence::test::TempDir dir;
  const auto truth = cadence::test::beat_grid(0.3, 14.5, {128.0});
  const auto x = cadence::test::drum_pattern(truth, 15.0, 44100.0);
  cadence::audio::write_wav_pcm16(dir / "d.wav", x, 44100.0, 2);
  const auto a = analyze_music(dir / "d.wav");
  CHECK(a.sample_rate_hz == 44100.0);
  CHECK(a.channels == 2);
  CHECK(a.duration_s == Approx(15.0).margin(1e-3));
  CHECK(a.tempo_bpm == Approx(128.0).epsilon(0.02));
  CHECK(cadence::beat_f_measure(truth, a.beat_times_s, 0.070) > 0.97);
  REQUIRE(a.beat_strength.size() == a.beat_times_s.size());
  CHECK(*std::max_element(a.beat_strength.begin(), a.beat_strength.end()) == Approx(1.0));
  CHECK(*std::min_element(a.beat_strength.begin(), a.beat_strength.end()) >= 0.0);
  CHECK(a.waveform.points_per_s == 100.0);
  CHECK(a.waveform.peak.size() == Approx(1500).margin(1));
  CHECK(*std::max_element(a.waveform.peak.begin(), a.waveform.peak.end()) <= 1.0f);
  CHECK(a.envelope.frames_per_s == Approx(100.0).epsilon(0.01));
  CHECK(a.warnings.empty());
}

TEST_CASE("the same music at 8, 16, 48 and 96 kHz gives the same beats", "[audio][analyze]") {
  const auto truth = cadence::test::beat_grid(0.3, 11.5, {112.0});
  for (double rate : {8000.0, 16000.0, 48000.0, 96000.0}) {
    INFO(rate);
    const auto a = analyze_samples(cadence::test::drum_pattern(truth, 12.0, rate), rate);
    CHECK(a.tempo_bpm == Approx(112.0).epsilon(0.02));
    CHECK(cadence::beat_f_measure(truth, a.beat_times_s, 0.070) > 0.97);
  }
}

TEST_CASE("a very short file gives no tempo and no beats, without an exception", "[audio][analyze]") {
  const auto a = analyze_samples(std::vector<float>(1000, 0.25f), 22050.0);
  CHECK(a.tempo_bpm == 0.0);
  CHECK(a.beat_times_s.empty());
  CHECK(a.duration_s == Approx(1000.0 / 22050.0));
}

TEST_CASE("silence is not an error: tempo 0, no beats, a warning", "[audio][analyze]") {
  const std::vector<float> x(22050 * 3, 0.0f);
  const auto a = analyze_samples(x, 22050.0, {}, "quiet.wav");
  CHECK(a.tempo_bpm == 0.0);
  CHECK(a.beat_times_s.empty());
  CHECK(a.confidence == 0.0);
  REQUIRE(a.warnings.size() == 2);
  CHECK_THAT(a.warnings.front(), Catch::Contains("quiet.wav: silent"));
  CHECK_THAT(a.warnings.back(), Catch::Contains("quiet.wav: no steady beat"));
}

namespace {

bool warns_no_steady_beat(const cadence::audio::MusicAnalysis& a) {
  return std::any_of(a.warnings.begin(), a.warnings.end(),
                     [](const std::string& w) { return w.find("no steady beat") != std::string::npos; });
}

}  // namespace

TEST_CASE("a steady tone and white noise: confidence <= 0.3 and 'no steady beat'", "[audio][analyze][confidence]") {
  constexpr double rate = 22050.0;
  std::vector<float> tone(static_cast<std::size_t>(20 * rate)), noise(tone.size());
  std::mt19937 rng(3);
  std::normal_distribution<float> gauss(0.0f, 0.2f);
  for (std::size_t i = 0; i < tone.size(); ++i) {
    tone[i] = static_cast<float>(0.5 * std::sin(2.0 * std::numbers::pi * 440.0 * static_cast<double>(i) / rate));
    noise[i] = gauss(rng);
  }
  for (const auto* x : {&tone, &noise}) {
    const auto a = analyze_samples(*x, rate, {}, x == &tone ? "tone" : "noise");
    INFO((x == &tone ? "tone" : "noise") << ": confidence " << a.confidence << ", " << a.beat_times_s.size()
                                          << " beats, flux scale " << a.envelope.flux_scale);
    CHECK(a.confidence <= 0.3);
    CHECK(warns_no_steady_beat(a));
    CHECK(a.beat_confidence.size() == a.beat_times_s.size());
  }
}

TEST_CASE("a drum pattern: confidence >= 0.5 per track and on most beats, no warning", "[audio][analyze][confidence]") {
  const auto truth = cadence::test::beat_grid(0.3, 19.5, {104.0});
  const auto a = analyze_samples(cadence::test::drum_pattern(truth, 20.0, 22050.0), 22050.0);
  CHECK(a.confidence >= 0.5);
  CHECK_FALSE(warns_no_steady_beat(a));
  REQUIRE(a.beat_confidence.size() == a.beat_times_s.size());
  const auto confident = std::count_if(a.beat_confidence.begin(), a.beat_confidence.end(), [](double c) { return c >= 0.5; });
  CHECK(static_cast<double>(confident) >= 0.8 * static_cast<double>(a.beat_confidence.size()));
  for (double c : a.beat_confidence) CHECK((c >= 0.0 && c <= 1.0));
}

TEST_CASE("a bad waveform resolution is a ParameterError", "[audio][analyze]") {
  cadence::audio::AnalyzeOptions o;
  o.waveform_points_per_s = 0.0;
  REQUIRE_THROWS_WITH(analyze_samples(std::vector<float>(100, 0.0f), 22050.0, o), Catch::Contains("waveform_points_per_s=0"));
}

// Integration: the development corpus with exact beat times (../shared/data/audio).
TEST_CASE("development corpus: mean F >= 0.90 (+-70 ms, after 5 s) and tempo within 4 %", "[audio][analyze][corpus]") {
  CADENCE_REQUIRE_SHARED(shared);
  const auto dir = shared / "data" / "audio";
  double sum_f = 0.0;
  int files = 0, tempo_ok = 0, tempo_octave_ok = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    if (e.path().extension() != ".wav") continue;
    std::vector<double> ref;
    std::ifstream in(std::filesystem::path(e.path()).replace_extension(".beats"));
    for (double t; in >> t;) ref.push_back(t);
    double ref_bpm = 0.0;
    std::ifstream(std::filesystem::path(e.path()).replace_extension(".tempo")) >> ref_bpm;
    const auto a = analyze_music(e.path());
    const double f = cadence::beat_f_measure(cadence::trim_beats(ref, 5.0), cadence::trim_beats(a.beat_times_s, 5.0), 0.070);
    UNSCOPED_INFO(e.path().filename().string() << ": F " << f << ", tempo " << a.tempo_bpm << " (ref " << ref_bpm << ")");
    sum_f += f;
    ++files;
    tempo_ok += std::abs(a.tempo_bpm - ref_bpm) <= 0.04 * ref_bpm;
    for (double m : {1.0, 2.0, 0.5, 3.0, 1.0 / 3.0})
      if (std::abs(a.tempo_bpm - m * ref_bpm) <= 0.04 * m * ref_bpm) {
        ++tempo_octave_ok;
        break;
      }
  }
  REQUIRE(files == 8);
  CHECK(sum_f / files >= 0.90);
  CHECK(tempo_ok >= 7);
  CHECK(tempo_octave_ok == files);
}
