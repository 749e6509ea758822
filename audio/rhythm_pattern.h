// Rhythm-pattern phase decision: are the tracked beats on the beat or half a beat off?
//
// Follows the observation model of Krebs, Böck & Widmer, "Rhythmic pattern modeling for beat and downbeat
// tracking in musical audio", ISMIR 2013 (bar-long onset patterns in a low and a high band, one Gaussian
// mixture per bar position and pattern, the patterns found by k-means over annotated bars), which the
// bar-pointer model of Krebs, Böck & Widmer, "An efficient state-space model for joint tempo and meter
// tracking", ISMIR 2015, decodes jointly with tempo. Departures, to keep the cost to O(beats) after the
// existing tracker: no joint decoding: the tempo and the beats come from the DP tracker (beats.h), and the
// patterns only score a few alignments of the tracked beats (the beats as tracked and shifted by half a
// beat, each at every bar phase); three bands (below low_band_max_hz, to 2 kHz, above 2 kHz, the
// OnsetEnvelope's low_values / mid_values / high_values) instead of two; a 16th-note grid (4 positions
// per beat: 16 per bar of 4, 12 per bar of 3) instead of 64 per bar; one diagonal Gaussian per position,
// band and pattern instead of a 2-component mixture; one pattern for the whole excerpt (the best-scoring
// one) instead of a pattern state. The patterns are learned by bench/learn_rhythm_patterns from annotated
// beats and bar starts and stored in audio/rhythm_patterns_data.h (provenance there; figures:
// docs/music-analysis.md, "Rhythm patterns").
#pragma once

#include <cmath>
#include <cstddef>
#include <span>
#include <vector>

#include "audio/onset.h"

namespace cadence::audio {

constexpr int kPatternBands = 3;      // low, mid, high
constexpr int kGridPerBeat = 4;       // grid positions per beat (16th notes in a quarter-note beat)
constexpr int kMaxPatternPositions = 4 * kGridPerBeat;

// One learned bar pattern: per grid position and band, the mean and variance of the grid feature
// (rhythm_grid). Arrays hold positions() x kPatternBands values, row-major (position, then band).
struct RhythmPattern {
  int beats_per_bar = 4;            // 3 or 4
  double weight = 0.0;              // share of the training bars in this pattern
  std::vector<double> mean;
  std::vector<double> variance;     // > 0
  int positions() const { return beats_per_bar * kGridPerBeat; }
};

// Onset features on a grid of kGridPerBeat positions per beat interval (position k of interval i at
// beat_i + k/kGridPerBeat * (beat_{i+1} - beat_i), the last beat's own position closing the grid):
// for each band, the largest onset strength within +-20 ms, divided by that band's mean over the grid
// (the per-excerpt normalization), then log(1 + x). values holds positions x kPatternBands, row-major.
// Empty when the envelope lacks the band envelopes or there are fewer than two beats.
struct RhythmGrid {
  std::vector<double> values;
  std::size_t positions() const { return values.size() / kPatternBands; }
};
RhythmGrid rhythm_grid(const OnsetEnvelope& envelope, const std::vector<double>& beat_times_s);

// Log-likelihood of the bar starting at grid position start under a pattern (diagonal Gaussian).
// Requires start + pattern.positions() <= grid.positions().
double bar_log_likelihood(const RhythmPattern& pattern, const RhythmGrid& grid, std::size_t start);

// Mean log-likelihood per beat of the best pattern at its best bar phase, with the bars aligned on the
// beats (on_beat) or half a beat later (off_beat: the grid shifted by kGridPerBeat / 2). Both are
// -infinity when the grid holds less than two bars of any pattern's meter.
// off_bar_share: the share of bars in which the best off-beat alignment's bar (pattern and phase) scores
// higher than the bar two grid positions before it under the best on-beat alignment (0 when not scored).
struct PhaseScore {
  double on_beat = 0.0;
  double off_beat = 0.0;
  double off_bar_share = 0.0;
  // > 0: the off-beat alignment fits the patterns better; 0 when either is not scored.
  double margin() const { return std::isfinite(on_beat) && std::isfinite(off_beat) ? off_beat - on_beat : 0.0; }
};
PhaseScore score_phase(const RhythmGrid& grid, std::span<const RhythmPattern> patterns);

// The patterns of audio/rhythm_patterns_data.h.
const std::vector<RhythmPattern>& learned_rhythm_patterns();

}  // namespace cadence::audio
