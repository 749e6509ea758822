// Tempo estimation from an onset envelope.
//
// Periodicity: autocorrelation of the (mean-removed) envelope, then a comb over the first multiples of
// each lag (Davies & Plumbley, "Context-dependent beat tracking of musical audio", IEEE TASLP 15(3), 2007,
// sec. III-B) so a lag gets credit for the bar-level periodicities it explains. Tempo prior: log-normal
// in BPM, centred on prior_center_bpm (or on tempo_hint_bpm when given, with hint_width_octaves), as in
// Ellis 2007 sec. 3.2. Ambiguity: the candidates tau, 2 tau, tau / 2, 3 tau / 2 and 2 tau / 3 of the best
// prior-weighted lag are compared explicitly (TempoEstimate::candidates) and the winner is the best
// prior-weighted salience among the metrical levels (documented in docs/music-analysis.md).
// Local tempo curve: the same salience on windows of window_s seconds every hop_s, and a Viterbi path over
// a log-spaced BPM grid that pays change_penalty per octave of change, so an abrupt change costs one jump
// and a steady tempo stays flat. All BPM values are quarter-note beats per minute as the tracker beats.
#pragma once

#include <vector>

#include "audio/onset.h"

namespace cadence::audio {

struct TempoOptions {
  double min_bpm = 40.0;               // lowest tempo considered, (0, max_bpm)
  double max_bpm = 240.0;              // highest tempo considered, (min_bpm, 400]
  double tempo_hint_bpm = 0.0;         // 0 = none; else the prior is centred here, in [min_bpm, max_bpm]
  double prior_center_bpm = 130.0;     // centre of the log-normal prior without a hint, BPM (chosen on
                                       // the tuning half of audio-dev2, docs/music-analysis.md)
  double prior_width_octaves = 1.0;    // its standard deviation in octaves, > 0
  double hint_width_octaves = 0.2;     // the prior's width around a hint, > 0
  double window_s = 8.0;               // local tempo window, s, >= 2
  double hop_s = 0.5;                  // local tempo hop, s, > 0
  double change_penalty = 12.0;        // Viterbi cost of a tempo change per octave (in salience units)
};

struct TempoCandidate {
  double tempo_bpm = 0.0;
  double salience = 0.0;          // comb-autocorrelation salience, normalized (best = 1)
  double weighted = 0.0;          // salience times the prior
};

struct TempoEstimate {
  double tempo_bpm = 0.0;                  // global tempo (0 for silence / no periodicity)
  std::vector<TempoCandidate> candidates;  // tempo_bpm first, then its metrical relatives in range
  std::vector<double> curve_times_s;       // local tempo curve: window centres, s, ascending
  std::vector<double> curve_bpm;           // local tempo at each centre, BPM (same length)
  double bpm_at(double time_s) const;      // piecewise-linear lookup (tempo_bpm if the curve is empty)
};

// Throws ParameterError naming the option for an out-of-range option, or for an invalid envelope
// (validate_envelope). A silent or aperiodic envelope gives tempo_bpm == 0 and an empty curve.
TempoEstimate estimate_tempo(const OnsetEnvelope& envelope, const TempoOptions& options = {});

// Tempo in BPM refined by least-squares regression of beat time on beat index (no lag-quantization
// bias): over windows of window_beats consecutive beats the slope gives a local period; the result is
// 60 / (duration-weighted median local period), i.e. the tempo that covers most of the music, which for a
// steady tempo equals the regression over all beats. Fewer than 2 beats -> 0. Beats must be ascending.
double tempo_from_beats(const std::vector<double>& beat_times_s, int window_beats = 8);

}  // namespace cadence::audio
