#include "audio/rhythm_pattern.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "audio/rhythm_patterns_data.h"

namespace cadence::audio {

RhythmGrid rhythm_grid(const OnsetEnvelope& envelope, const std::vector<double>& beat_times_s) {
  RhythmGrid grid;
  const std::size_t frames = envelope.values.size();
  const std::vector<double>* bands[kPatternBands] = {&envelope.low_values, &envelope.mid_values, &envelope.high_values};
  for (const std::vector<double>* band : bands)
    if (band->size() != frames || frames == 0) return grid;
  const std::size_t n = beat_times_s.size();
  if (n < 2) return grid;
  const double fps = envelope.frames_per_s;
  const long reach = std::max(1L, std::lround(0.02 * fps));
  const std::size_t positions = kGridPerBeat * (n - 1) + 1;
  grid.values.resize(positions * kPatternBands);
  for (std::size_t p = 0; p < positions; ++p) {
    const std::size_t i = p / kGridPerBeat, k = p % kGridPerBeat;
    const double t = i + 1 < n ? beat_times_s[i] + static_cast<double>(k) / kGridPerBeat * (beat_times_s[i + 1] - beat_times_s[i])
                               : beat_times_s[i];
    for (int b = 0; b < kPatternBands; ++b) grid.values[p * kPatternBands + b] = envelope_peak_near(*bands[b], fps, t, reach);
  }
  // Per-excerpt normalization: each band over its mean on the grid, so a pattern describes where the
  // onsets of a band fall within the bar, not how loud the band is.
  for (int b = 0; b < kPatternBands; ++b) {
    double mean = 0.0;
    for (std::size_t p = 0; p < positions; ++p) mean += grid.values[p * kPatternBands + b];
    mean /= static_cast<double>(positions);
    for (std::size_t p = 0; p < positions; ++p) {
      double& v = grid.values[p * kPatternBands + b];
      v = mean > 1e-12 ? std::log1p(v / mean) : 0.0;
    }
  }
  return grid;
}

double bar_log_likelihood(const RhythmPattern& pattern, const RhythmGrid& grid, std::size_t start) {
  const std::size_t count = static_cast<std::size_t>(pattern.positions()) * kPatternBands;
  const double* x = grid.values.data() + start * kPatternBands;
  double sum = 0.0;
  for (std::size_t j = 0; j < count; ++j) {
    const double d = x[j] - pattern.mean[j];
    sum -= 0.5 * (d * d / pattern.variance[j] + std::log(2.0 * std::numbers::pi * pattern.variance[j]));
  }
  return sum;
}

PhaseScore score_phase(const RhythmGrid& grid, std::span<const RhythmPattern> patterns) {
  constexpr double kNone = -std::numeric_limits<double>::infinity();
  PhaseScore score{kNone, kNone, 0.0};
  const std::size_t positions = grid.positions();
  const RhythmPattern* best_pattern[2] = {nullptr, nullptr};  // on-beat, off-beat
  std::size_t best_offset[2] = {0, 0};
  for (const RhythmPattern& pattern : patterns) {
    const auto bar = static_cast<std::size_t>(pattern.positions());
    // Every bar phase of both alignments: offsets 0, 4, 8, ... are the beats as tracked (a downbeat on
    // each beat in turn), offsets 2, 6, ... the beats half a beat later.
    for (std::size_t offset = 0; offset < bar; offset += kGridPerBeat / 2) {
      if (offset + 2 * bar > positions) continue;
      double sum = 0.0;
      std::size_t bars = 0;
      for (std::size_t start = offset; start + bar <= positions; start += bar, ++bars) sum += bar_log_likelihood(pattern, grid, start);
      const double per_beat = sum / static_cast<double>(bars * static_cast<std::size_t>(pattern.beats_per_bar));
      const int off = offset % kGridPerBeat == 0 ? 0 : 1;
      double& best = off ? score.off_beat : score.on_beat;
      if (per_beat > best) {
        best = per_beat;
        best_pattern[off] = &pattern;
        best_offset[off] = offset;
      }
    }
  }
  if (best_pattern[0] == nullptr || best_pattern[1] == nullptr) return score;
  // Bar by bar: each off-beat bar against the on-beat bar that starts half a beat before it.
  const auto on_bar = static_cast<std::size_t>(best_pattern[0]->positions());
  const auto off_bar = static_cast<std::size_t>(best_pattern[1]->positions());
  std::size_t won = 0, compared = 0;
  for (std::size_t start = best_offset[1]; start + off_bar <= positions; start += off_bar) {
    const std::size_t on_start = start - kGridPerBeat / 2;
    if (on_start + on_bar > positions) continue;
    const double off_ll = bar_log_likelihood(*best_pattern[1], grid, start) / best_pattern[1]->beats_per_bar;
    const double on_ll = bar_log_likelihood(*best_pattern[0], grid, on_start) / best_pattern[0]->beats_per_bar;
    won += off_ll > on_ll;
    ++compared;
  }
  score.off_bar_share = compared > 0 ? static_cast<double>(won) / static_cast<double>(compared) : 0.0;
  return score;
}

const std::vector<RhythmPattern>& learned_rhythm_patterns() {
  static const std::vector<RhythmPattern> patterns = [] {
    std::vector<RhythmPattern> out;
    for (const auto& data : generated::kRhythmPatterns) {
      RhythmPattern p;
      p.beats_per_bar = data.beats_per_bar;
      p.weight = data.weight;
      const auto count = static_cast<std::size_t>(p.positions() * kPatternBands);
      p.mean.assign(data.mean.begin(), data.mean.begin() + static_cast<std::ptrdiff_t>(count));
      p.variance.assign(data.variance.begin(), data.variance.begin() + static_cast<std::ptrdiff_t>(count));
      out.push_back(std::move(p));
    }
    return out;
  }();
  return patterns;
}

}  // namespace cadence::audio
