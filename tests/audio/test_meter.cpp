// The metrical decisions of track_beats (beats.h, "Metrical level") on synthetic music whose beat is known
// by construction: triple meter, accents on the off-beats, half-time drums, a tempo change, and a
// dotted-rhythm accent pattern that puts the strongest periodicity at 3/2 of the beat.
// Known failure, tagged [!mayfail] (docs/music-analysis.md, "Known failures"): with off-beat accents louder
// than the on-beat kick the tracker follows the accents, half a beat late; the learned rhythm patterns
// (audio/rhythm_pattern.h) do not move this bare kick-and-click case, which none of their bars resembles.
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include <catch2/catch.hpp>

#include "audio/beats.h"
#include "audio/onset.h"
#include "core/beat_metrics.h"
#include "synth.h"

using cadence::audio::onset_strength;
using cadence::audio::track_beats;

namespace {

constexpr double kRate = 22050.0;

// A kick drum (110 -> 45 Hz sweep, 0.25 s) at t_s.
void add_kick(std::vector<float>& out, double t_s, double amp) {
  double phase = 0.0;
  const auto start = static_cast<long>(std::lround(t_s * kRate));
  for (long i = 0; i < static_cast<long>(0.25 * kRate) && start + i < static_cast<long>(out.size()); ++i) {
    const double s = static_cast<double>(i) / kRate;
    phase += 2.0 * std::numbers::pi * (45.0 + 65.0 * std::exp(-s / 0.03)) / kRate;
    out[static_cast<std::size_t>(start + i)] += static_cast<float>(amp * std::exp(-s / 0.08) * std::sin(phase));
  }
}

// A snare-like noise burst (0.12 s) at t_s.
void add_snare(std::vector<float>& out, double t_s, double amp, std::mt19937& rng) {
  std::normal_distribution<double> noise(0.0, 1.0);
  const auto start = static_cast<long>(std::lround(t_s * kRate));
  for (long i = 0; i < static_cast<long>(0.12 * kRate) && start + i < static_cast<long>(out.size()); ++i)
    out[static_cast<std::size_t>(start + i)] += static_cast<float>(amp * std::exp(-static_cast<double>(i) / kRate / 0.04) * noise(rng));
}

// Clicks on beat i (on_amp at on_hz) and on the 8th note after it (off_amp at off_hz; none after the last beat).
void add_eighth_clicks(std::vector<float>& out, const std::vector<double>& beats, std::size_t i, double on_amp, double on_hz,
                       double off_amp, double off_hz) {
  cadence::test::add_click(out, kRate, beats[i], on_amp, on_hz);
  if (i + 1 < beats.size()) cadence::test::add_click(out, kRate, 0.5 * (beats[i] + beats[i + 1]), off_amp, off_hz);
}

double f_measure(const std::vector<double>& truth, const cadence::audio::BeatTrack& track) {
  return cadence::beat_f_measure(cadence::trim_beats(truth, 5.0), cadence::trim_beats(track.beat_times_s, 5.0), 0.070);
}

// The track of x is at bpm (within 4 %) and on the beats (F > 0.95 after 5 s).
void check_tracked_at(const std::vector<float>& x, const std::vector<double>& beats, double bpm) {
  const auto track = track_beats(onset_strength(x, kRate));
  CHECK(track.tempo_bpm == Approx(bpm).epsilon(0.04));
  CHECK(f_measure(beats, track) > 0.95);
}

}  // namespace

TEST_CASE("triple meter: a waltz at 150 BPM is tracked at 150 with 3 beats per bar", "[audio][beats][meter]") {
  const auto beats = cadence::test::beat_grid(0.3, 29.5, {150.0});
  std::vector<float> x(static_cast<std::size_t>(30.0 * kRate), 0.0f);
  std::mt19937 rng(11);
  for (std::size_t i = 0; i < beats.size(); ++i) {
    if (i % 3 == 0) add_kick(x, beats[i], 0.6);           // "oom" on the bar start
    else add_snare(x, beats[i], 0.15, rng);               // "pah pah"
    cadence::test::add_click(x, kRate, beats[i], 0.1, 3000.0);
  }
  const auto track = track_beats(onset_strength(x, kRate));
  CHECK(track.tempo_bpm == Approx(150.0).epsilon(0.04));
  CHECK(f_measure(beats, track) > 0.95);
  CHECK(track.beats_per_bar == 3);
}

TEST_CASE("triple meter with a two-bar accent pattern: a waltz at 84 BPM is not halved", "[audio][beats][meter]") {
  // Nothing sounds between the beats and the full-band accents fall on every other beat (beats 1 and 3 of
  // one bar, 2 of the next), which alone reads as a tatum grouped in pairs; the kick on every bar start
  // groups the beats in threes, so the level stays the beat (beats.h, "Metrical check").
  const auto beats = cadence::test::beat_grid(0.3, 29.5, {84.0});
  std::vector<float> x(static_cast<std::size_t>(30.0 * kRate), 0.0f);
  for (std::size_t i = 0; i < beats.size(); ++i) {
    if (i % 3 == 0) add_kick(x, beats[i], 0.6);
    cadence::test::add_click(x, kRate, beats[i], i % 2 == 0 ? 0.4 : 0.05, 3000.0);
  }
  check_tracked_at(x, beats, 84.0);
}

TEST_CASE("accents on the off-beats do not move the beats: kick on the beat, loud hats between",
          "[audio][beats][meter][!mayfail]") {
  const auto beats = cadence::test::beat_grid(0.3, 29.5, {124.0});
  std::vector<float> x(static_cast<std::size_t>(30.0 * kRate), 0.0f);
  for (std::size_t i = 0; i + 1 < beats.size(); ++i) {
    add_kick(x, beats[i], 0.6);
    cadence::test::add_click(x, kRate, 0.5 * (beats[i] + beats[i + 1]), 0.6, 6000.0);  // off-beat "skank"
  }
  check_tracked_at(x, beats, 124.0);
}

TEST_CASE("half-time drums over a steady quarter-note pulse: the beat stays the quarter note", "[audio][beats][meter]") {
  const auto beats = cadence::test::beat_grid(0.3, 29.5, {140.0});
  std::vector<float> x(static_cast<std::size_t>(30.0 * kRate), 0.0f);
  std::mt19937 rng(5);
  for (std::size_t i = 0; i < beats.size(); ++i) {
    if (i % 4 == 0) add_kick(x, beats[i], 0.6);       // kick on 1
    if (i % 4 == 2) add_snare(x, beats[i], 0.4, rng);  // snare on 3: the half-time backbeat
    add_eighth_clicks(x, beats, i, 0.25, 5000.0, 0.08, 7000.0);  // hats on every quarter note, softer between
  }
  check_tracked_at(x, beats, 140.0);
}

TEST_CASE("a tempo change 100 -> 130 BPM in a drum pattern is followed", "[audio][beats][meter]") {
  const auto beats = cadence::test::beat_grid(0.3, 39.5, {100.0, 130.0}, {20.0});
  const auto track = track_beats(onset_strength(cadence::test::drum_pattern(beats, 40.0, kRate), kRate));
  CHECK(f_measure(beats, track) > 0.9);
  CHECK(track.confidence >= 0.5);
}

TEST_CASE("a dotted accent pattern (3 + 3 + 2 eighths) at 120 BPM is tracked at 120, not 80", "[audio][beats][meter]") {
  const auto beats = cadence::test::beat_grid(0.3, 29.5, {120.0});
  std::vector<float> x(static_cast<std::size_t>(30.0 * kRate), 0.0f);
  for (std::size_t i = 0; i + 1 < beats.size(); ++i) {
    const double eighth = 0.5 * (beats[i + 1] - beats[i]);
    cadence::test::add_click(x, kRate, beats[i], 0.2, 4000.0);
    cadence::test::add_click(x, kRate, beats[i] + eighth, 0.2, 4000.0);
    // Tresillo accents on eighths 0, 3 and 6 of each bar of 8 eighths.
    const std::size_t bar_eighth = (2 * i) % 8;
    for (std::size_t e : {bar_eighth, bar_eighth + 1})
      if (e == 0 || e == 3 || e == 6) add_kick(x, beats[i] + static_cast<double>(e - bar_eighth) * eighth, 0.6);
  }
  const auto track = track_beats(onset_strength(x, kRate));
  CHECK(track.tempo_bpm == Approx(120.0).epsilon(0.04));
  CHECK(f_measure(beats, track) > 0.9);
}

TEST_CASE("a real tie: a kick on every other beat of 180 BPM over even 8th-note hats is tracked at 180, not 90",
          "[audio][beats][meter][tie]") {
  // At 90 BPM the hats on the midpoints and those on the quarter points are equally strong and fall on a
  // grid: the levels 90 and 180 show the same subdivision evidence, and the prior breaks the tie towards
  // 180, the nearer to its centre (beats.h, "Metrical tie"). Without the tie rule this is tracked at 90.
  const auto beats = cadence::test::beat_grid(0.3, 29.5, {180.0});
  std::vector<float> x(static_cast<std::size_t>(30.0 * kRate), 0.0f);
  for (std::size_t i = 0; i < beats.size(); ++i) {
    if (i % 2 == 0) add_kick(x, beats[i], 0.6);
    add_eighth_clicks(x, beats, i, 0.05, 7000.0, 0.05, 7000.0);
  }
  check_tracked_at(x, beats, 180.0);
}

TEST_CASE("a 60 BPM ballad with onsets on the beats only is not doubled", "[audio][beats][meter][tie]") {
  // Nothing sounds between the beats: no subdivision to compare, so no tie, although 120 BPM is nearer
  // the prior centre.
  const auto beats = cadence::test::beat_grid(0.3, 29.5, {60.0});
  std::vector<float> x(static_cast<std::size_t>(30.0 * kRate), 0.0f);
  for (std::size_t i = 0; i < beats.size(); ++i) {
    add_kick(x, beats[i], i % 4 == 0 ? 0.6 : 0.4);
    cadence::test::add_click(x, kRate, beats[i], 0.2, 2000.0);
  }
  check_tracked_at(x, beats, 60.0);
}
