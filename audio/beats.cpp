#include "audio/beats.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>
#include <string>

#include "core/error.h"
#include "core/numerics.h"
#include "core/units.h"

namespace cadence::audio {
namespace {

// Metrical check thresholds (docs/music-analysis.md): a level whose midpoints carry under 10 % of the
// onset strength of its beats has no subdivision (it is the tatum), and beats alternating by more than
// 15 % in strength (full band or bass) are grouped in pairs, so the beat is the level above.
constexpr double kTatumMidRatio = 0.10;
constexpr double kAccentAlternation = 0.85;
// Triple grouping (docs/music-analysis.md): the bass accent contrast of the beats at a period of three
// beats must reach 0.5 and twice the contrast at a period of two for the level to count as the beat of a
// triple meter, which the metrical check then leaves alone. Chosen on the tuning half of audio-dev2.
constexpr double kTripleBassContrast = 0.5;
constexpr double kTripleOverDuple = 2.0;
// Metrical level (beats.h): midpoint ratios below which a level's midpoints count as empty and above which
// as filled, the periodicity a relative level needs, the share of the current level's onset strength its
// beats must reach, and the midpoint ratio a non-binary relative needs. Chosen on the tuning half of
// audio-dev2 (docs/music-analysis.md).
constexpr double kEmptyMidpoints = 0.25;
constexpr double kFilledMidpoints = 0.5;
constexpr double kLevelPeriodicity = 0.25;
constexpr double kLevelOnShare = 0.75;
constexpr double kRelativeMidpoints = 0.35;
// Metrical tie (beats.h): the level twice as fast ties with the tracked one when the quarter points of the
// tracked beats (that level's midpoints) carry at least kTieSubdivision of the onset strength at the
// tracked midpoints (the beats it would add), and at least kTieGridContrast times that at the eighth
// points between them (the onsets form a grid rather than a spread). Chosen in the gaps of the values of
// the tuning half of audio-dev2 (docs/music-analysis.md, "Metrical tie").
constexpr double kTieSubdivision = 0.9;
constexpr double kTieGridContrast = 2.0;
// Onset start (beats.h): a beat moves back to the first frame of its onset's rise whose flux is at least
// this fraction of the onset's peak, by at most kOnsetStartMaxS; chosen on the tuning half of audio-dev2.
constexpr double kOnsetStartFraction = 0.5;
constexpr double kOnsetStartMaxS = 0.08;
// Flux at a beat (in OnsetEnvelope::flux_scale units) below which its confidence is scaled down: a note
// onset raises the log10 level of several bands by ~0.5 or more each, while the leakage and rounding
// flicker of a steady tone sums to a few tenths over all bands.
constexpr double kMinBeatFlux = 1.0;
// Beats either side of a beat over which its confidence (periodicity) is measured.
constexpr long kConfidenceSpanBeats = 4;

void validate(const BeatOptions& o) {
  auto fail = [](const char* name, double v, const char* rule) {
    std::ostringstream msg;
    msg << "beats: " << name << "=" << v << " " << rule;
    throw ParameterError(msg.str());
  };
  if (!(o.tightness > 0.0)) fail("tightness", o.tightness, "must be > 0");
  if (!(o.onset_smoothing_s >= 0.0 && o.onset_smoothing_s <= 0.2)) fail("onset_smoothing_s", o.onset_smoothing_s, "must be in [0, 0.2]");
  if (!(o.silence_threshold > 0.0 && o.silence_threshold < 1.0)) fail("silence_threshold", o.silence_threshold, "must be in (0, 1)");
  if (!(o.min_downbeat_confidence >= 0.0)) fail("min_downbeat_confidence", o.min_downbeat_confidence, "must be >= 0");
  for (std::size_t i = 0; i < o.rhythm_patterns.size(); ++i) {
    const RhythmPattern& p = o.rhythm_patterns[i];
    const std::string name = "beats: rhythm_patterns[" + std::to_string(i) + "]";
    if (p.beats_per_bar != 3 && p.beats_per_bar != 4)
      throw ParameterError(name + ".beats_per_bar=" + std::to_string(p.beats_per_bar) + " must be 3 or 4");
    const auto values = static_cast<std::size_t>(p.positions() * kPatternBands);
    if (p.mean.size() != values || p.variance.size() != values)
      throw ParameterError(name + " has " + std::to_string(p.mean.size()) + " means and " + std::to_string(p.variance.size()) +
                           " variances, expected " + std::to_string(values) + " each (positions x bands)");
    for (std::size_t j = 0; j < values; ++j)
      if (!std::isfinite(p.mean[j]) || !(p.variance[j] > 0.0) || !std::isfinite(p.variance[j]))
        throw ParameterError(name + ": value " + std::to_string(j) + " must have a finite mean and a finite variance > 0");
  }
}

// Sub-frame position of a local maximum at frame f (core/numerics.h's parabola through f - 1, f, f + 1);
// a frame that is not a local maximum, or at an edge, stays where it is.
double refine_peak(const std::vector<double>& o, std::size_t f) {
  if (f == 0 || f + 1 >= o.size()) return static_cast<double>(f);
  const double y0 = o[f - 1], y1 = o[f], y2 = o[f + 1];
  if (!(y1 >= y0 && y1 >= y2)) return static_cast<double>(f);
  return static_cast<double>(f) + parabolic_peak_offset(y0, y1, y2);
}

}  // namespace

namespace {

// Accent contrast of beats at a grouping period of k beats in v: the mean strength of the strongest
// phase (i mod k) less the mean of the other phases, over the strongest (0: no grouping, 1: only one
// phase has onsets).
double grouping_contrast(const std::vector<double>& v, double frames_per_s, const std::vector<double>& beats_s,
                         std::size_t k, long reach) {
  std::vector<double> sum(k, 0.0);
  std::vector<double> count(k, 0.0);
  for (std::size_t i = 0; i < beats_s.size(); ++i) {
    sum[i % k] += envelope_peak_near(v, frames_per_s, beats_s[i], reach);
    count[i % k] += 1.0;
  }
  for (std::size_t j = 0; j < k; ++j) sum[j] = count[j] > 0.0 ? sum[j] / count[j] : 0.0;
  const auto strongest = static_cast<std::size_t>(std::max_element(sum.begin(), sum.end()) - sum.begin());
  double rest = 0.0;
  for (std::size_t j = 0; j < k; ++j)
    if (j != strongest) rest += sum[j] / static_cast<double>(k - 1);
  return sum[strongest] > 0.0 ? (sum[strongest] - rest) / sum[strongest] : 0.0;
}

// Triple grouping: the bass (kick, bass note) marks every third beat far more clearly than every other
// one. Such a level is the beat of a triple meter (the bar is three of its beats, Klapuri, Eronen & Astola
// 2006's measure level); halving it would put two bars' worth of beats in three.
bool bass_groups_in_threes(const OnsetEnvelope& envelope, const std::vector<double>& beats_s, long reach) {
  const std::vector<double>& low = envelope.low_values.empty() ? envelope.values : envelope.low_values;
  const double triple = grouping_contrast(low, envelope.frames_per_s, beats_s, 3, reach);
  const double duple = grouping_contrast(low, envelope.frames_per_s, beats_s, 2, reach);
  return triple >= kTripleBassContrast && triple >= kTripleOverDuple * duple;
}

// The metrical check (see beats.h): does the tracked level look like the tatum, with the beat one level up?
// Returns the phase (0 or 1) of the beats to keep, or -1 to keep the track as it is.
int tatum_phase(const OnsetEnvelope& envelope, const std::vector<double>& beats_s) {
  const std::size_t n = beats_s.size();
  if (n < 16) return -1;
  const double fps = envelope.frames_per_s;
  const long reach = std::max(1L, std::lround(0.02 * fps));
  double on = 0.0, mid = 0.0;
  double full[2] = {0.0, 0.0}, bass[2] = {0.0, 0.0};
  const std::vector<double>& low = envelope.low_values.empty() ? envelope.values : envelope.low_values;
  for (std::size_t i = 0; i < n; ++i) {
    const double o = envelope_peak_near(envelope.values, fps, beats_s[i], reach);
    full[i % 2] += o;
    bass[i % 2] += envelope_peak_near(low, fps, beats_s[i], reach);
    if (i + 1 < n) {
      on += o;
      mid += envelope_peak_near(envelope.values, fps, 0.5 * (beats_s[i] + beats_s[i + 1]), reach);
    }
  }
  if (!(on > 0.0)) return -1;
  const double ratio = [](const double* x) { return std::max(x[0], x[1]) > 0.0 ? std::min(x[0], x[1]) / std::max(x[0], x[1]) : 1.0; }(full);
  const double bass_ratio = [](const double* x) { return std::max(x[0], x[1]) > 0.0 ? std::min(x[0], x[1]) / std::max(x[0], x[1]) : 1.0; }(bass);
  if (mid / on >= kTatumMidRatio || std::min(ratio, bass_ratio) >= kAccentAlternation) return -1;
  if (bass_groups_in_threes(envelope, beats_s, reach)) return -1;
  return bass[1] > bass[0] ? 1 : 0;
}

// Normalized autocorrelation of o[lo, hi) at lag, with the segment mean removed.
double window_acf(const std::vector<double>& o, long lo, long hi, long lag) {
  lo = std::max(0L, lo);
  hi = std::min(static_cast<long>(o.size()), hi);
  if (hi - lo < 2 * lag + 2 || lag < 1) return 0.0;
  double mean = 0.0;
  for (long t = lo; t < hi; ++t) mean += o[static_cast<std::size_t>(t)];
  mean /= static_cast<double>(hi - lo);
  double energy = 0.0, cross = 0.0;
  for (long t = lo; t < hi; ++t) {
    const double x = o[static_cast<std::size_t>(t)] - mean;
    energy += x * x;
    if (t + lag < hi) cross += x * (o[static_cast<std::size_t>(t + lag)] - mean);
  }
  // Scaled for the shorter overlap at this lag, so a perfectly periodic segment gives 1.
  const double overlap = static_cast<double>(hi - lo - lag) / static_cast<double>(hi - lo);
  return energy > 0.0 ? cross / (energy * overlap) : 0.0;
}

// Per beat: the best normalized autocorrelation of o within +-kConfidenceSpanBeats beats, at the beat's
// own period (mean of its two inter-beat intervals) +-2 frames, or (with pairs) at twice that period too.
std::vector<double> beat_acf(const std::vector<double>& o, double frames_per_s, const std::vector<double>& beat_times_s,
                             bool pairs) {
  const std::size_t n = beat_times_s.size();
  std::vector<double> out(n, 0.0);
  if (n < 3) return out;
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t a = i == 0 ? 0 : i - 1, b = std::min(n - 1, i + 1);
    const double period_s = (beat_times_s[b] - beat_times_s[a]) / static_cast<double>(b - a);
    const long lag = std::lround(period_s * frames_per_s);
    const long centre = std::lround(beat_times_s[i] * frames_per_s);
    const long lo = centre - kConfidenceSpanBeats * lag, hi = centre + kConfidenceSpanBeats * lag + 1;
    double best = -1.0;
    for (long multiple = 1; multiple <= (pairs ? 2 : 1); ++multiple)
      for (long d = -2; d <= 2; ++d) best = std::max(best, window_acf(o, lo, hi, multiple * lag + d));
    out[i] = best;
  }
  return out;
}

// The tempo by regression over the final beat times, per-beat confidence, and the downbeats when asked
// for and confident.
void finish_track(BeatTrack& track, const OnsetEnvelope& envelope, const BeatOptions& options) {
  track.tempo_bpm = tempo_from_beats(track.beat_times_s);
  const std::vector<double> o = gaussian_smooth(envelope.values, options.onset_smoothing_s * envelope.frames_per_s);
  track.beat_confidence = beat_periodicity(o, envelope.frames_per_s, track.beat_times_s);
  // A beat whose flux is a flicker far below one note's onset marks no onset, however periodic.
  if (envelope.flux_scale > 0.0) {
    const long reach = std::max(1L, std::lround(0.02 * envelope.frames_per_s));
    for (std::size_t i = 0; i < track.beat_times_s.size(); ++i) {
      const double flux = envelope.flux_scale * envelope_peak_near(envelope.values, envelope.frames_per_s, track.beat_times_s[i], reach);
      track.beat_confidence[i] *= std::min(1.0, flux / kMinBeatFlux);
    }
  }
  track.confidence = track.beat_confidence.empty() ? 0.0 : percentile(track.beat_confidence, 50.0);
  if (!options.downbeats) return;
  const Downbeats d = estimate_downbeats(envelope, track.beat_times_s);
  if (d.confidence >= options.min_downbeat_confidence) {
    track.downbeat_times_s = d.downbeat_times_s;
    track.beats_per_bar = d.beats_per_bar;
  }
  track.downbeat_confidence = d.confidence;
}

}  // namespace

namespace {

// The beat DP at one metrical level (the body of track_beats with a given tempo), beats at the onsets' peaks.
BeatTrack track_level(const OnsetEnvelope& envelope, const TempoEstimate& tempo, const BeatOptions& options);
// Moves every beat (and downbeat) to the start of its onset's rise (beats.h, "Onset start").
void move_to_onset_starts(BeatTrack& track, const OnsetEnvelope& envelope);

TempoEstimate scaled(const TempoEstimate& tempo, double ratio) {
  TempoEstimate out = tempo;
  out.tempo_bpm *= ratio;
  for (double& b : out.curve_bpm) b *= ratio;
  return out;
}

// What a tracked level looks like: mean full-band onset strength (each the maximum within +-20 ms) at its
// beats, at the midpoints between them, at their quarter points (the stronger of 1/4 and 3/4 of each beat
// interval: the midpoints of the level twice as fast) and at their eighth points (the mean of 1/8, 3/8,
// 5/8, 7/8: between those), and its median periodicity (beat_periodicity at the beat period alone, before
// the [0, 1] mapping).
struct LevelEvidence {
  double on = 0.0;
  double mid = 0.0;
  double quarter = 0.0;
  double eighth = 0.0;
  double periodicity = 0.0;
  double mid_ratio() const { return on > 0.0 ? mid / on : 0.0; }
};

LevelEvidence level_evidence(const OnsetEnvelope& envelope, const std::vector<double>& beats_s) {
  LevelEvidence e;
  const std::size_t n = beats_s.size();
  if (n < 4) return e;
  const double fps = envelope.frames_per_s;
  const long reach = std::max(1L, std::lround(0.02 * fps));
  const auto at = [&](std::size_t i, double fraction) {
    return envelope_peak_near(envelope.values, fps, beats_s[i] + fraction * (beats_s[i + 1] - beats_s[i]), reach);
  };
  for (std::size_t i = 0; i + 1 < n; ++i) {
    e.on += at(i, 0.0);
    e.mid += at(i, 0.5);
    e.quarter += std::max(at(i, 0.25), at(i, 0.75));
    e.eighth += 0.25 * (at(i, 0.125) + at(i, 0.375) + at(i, 0.625) + at(i, 0.875));
  }
  const auto intervals = static_cast<double>(n - 1);
  e.on /= intervals;
  e.mid /= intervals;
  e.quarter /= intervals;
  e.eighth /= intervals;
  e.periodicity = percentile(beat_acf(envelope.values, fps, beats_s, false), 50.0);
  return e;
}

double prior_distance(double bpm, const TempoOptions& o) { return std::abs(std::log2(bpm / o.prior_center_bpm)); }

// Relative levels (see beats.h, "Metrical level"): a level with empty midpoints is a dotted or triplet
// relative of the beat (or the tatum), so its 3:2, 3:4, 4:3, 2:3 and 3:1 relatives are tried; a level
// with well-filled midpoints is the level below the beat's subdivision, so its double is tried. A
// relative qualifies when it is periodic, its beats land on onsets about as strong, and (for the
// non-binary ones) its own midpoints are filled; the qualifying level nearest the prior centre wins.
BeatTrack relative_level(const OnsetEnvelope& envelope, const BeatTrack& track, const BeatOptions& options) {
  const LevelEvidence current = level_evidence(envelope, track.beat_times_s);
  if (!(current.on > 0.0)) return track;
  const bool empty = current.mid_ratio() < kEmptyMidpoints;
  const bool filled = current.mid_ratio() >= kFilledMidpoints;
  if (!empty && !filled) return track;
  std::vector<double> ratios;
  if (empty) ratios = {1.5, 0.75, 4.0 / 3.0, 2.0 / 3.0, 3.0};
  else ratios = {2.0};
  BeatTrack best = track;
  double best_distance = empty ? std::numeric_limits<double>::infinity() : prior_distance(track.tempo.tempo_bpm, options.tempo);
  for (double r : ratios) {
    const double bpm = track.tempo.tempo_bpm * r;
    if (bpm < options.tempo.min_bpm || bpm > options.tempo.max_bpm) continue;
    BeatTrack candidate = track_level(envelope, scaled(track.tempo, r), options);
    const LevelEvidence e = level_evidence(envelope, candidate.beat_times_s);
    const bool ok = e.periodicity >= kLevelPeriodicity && e.on >= kLevelOnShare * current.on &&
                    (!empty || e.mid_ratio() >= kRelativeMidpoints);
    const double distance = prior_distance(candidate.tempo.tempo_bpm, options.tempo);
    if (ok && distance < best_distance) {
      best = std::move(candidate);
      best_distance = distance;
    }
  }
  return best;
}

// The metrical tie (see beats.h): when the level twice as fast has the same subdivision evidence as the
// tracked one, the two are a real tie and the prior decides: the double is taken when it is nearer the
// prior centre and its DP track is periodic.
BeatTrack double_on_tie(const OnsetEnvelope& envelope, const BeatTrack& track, const BeatOptions& options) {
  const double bpm = track.tempo.tempo_bpm;
  if (!(bpm > 0.0) || 2.0 * bpm > options.tempo.max_bpm) return track;
  if (!(prior_distance(2.0 * bpm, options.tempo) < prior_distance(bpm, options.tempo))) return track;
  const LevelEvidence e = level_evidence(envelope, track.beat_times_s);
  const bool subdivided = e.mid >= kEmptyMidpoints * e.on;
  const bool flat = e.quarter >= kTieSubdivision * e.mid && e.quarter >= kTieGridContrast * e.eighth;
  if (!(e.on > 0.0) || !subdivided || !flat) return track;
  BeatTrack candidate = track_level(envelope, scaled(track.tempo, 2.0), options);
  if (!(level_evidence(envelope, candidate.beat_times_s).periodicity >= kLevelPeriodicity)) return track;
  return candidate;
}

// The metrical check (see beats.h): a tatum-level track is lifted one level, every other beat kept.
BeatTrack lift_tatum(const OnsetEnvelope& envelope, const BeatTrack& track, const BeatOptions& options) {
  if (!(0.5 * track.tempo.tempo_bpm >= options.tempo.min_bpm)) return track;
  const int phase = tatum_phase(envelope, track.beat_times_s);
  if (phase < 0) return track;
  // One level up: every other beat, on the phase with the stronger bass onsets.
  BeatTrack up;
  up.tempo = scaled(track.tempo, 0.5);
  for (std::size_t i = static_cast<std::size_t>(phase); i < track.beat_times_s.size(); i += 2) {
    up.beat_times_s.push_back(track.beat_times_s[i]);
    up.beat_strength.push_back(track.beat_strength[i]);
  }
  finish_track(up, envelope, options);
  return up;
}

// The rhythm-pattern phase decision (beats.h): the beats half a beat later, when the learned patterns fit
// them clearly better. Each moved beat sits on the largest smoothed onset within +-20 ms of its midpoint.
BeatTrack pattern_phase(const OnsetEnvelope& envelope, const BeatTrack& track, const BeatOptions& options) {
  const std::vector<RhythmPattern>& patterns = options.rhythm_patterns.empty() ? learned_rhythm_patterns() : options.rhythm_patterns;
  if (patterns.empty() || track.beat_times_s.size() < 8) return track;
  const PhaseScore score = score_phase(rhythm_grid(envelope, track.beat_times_s), patterns);
  if (!(score.margin() > kRhythmPhaseMargin)) return track;
  const double fps = envelope.frames_per_s;
  const std::vector<double> o = gaussian_smooth(envelope.values, options.onset_smoothing_s * fps);
  const long reach = std::max(1L, std::lround(0.02 * fps));
  const long last = static_cast<long>(o.size()) - 1;
  // Candidate times: the midpoints, and half a beat before the first and after the last beat, which
  // are kept only where the music sounds (the onset level track_level counts as active).
  const std::vector<double>& b = track.beat_times_s;
  const std::size_t n = b.size();
  std::vector<double> centres{b[0] - 0.5 * (b[1] - b[0])};
  for (std::size_t i = 0; i + 1 < n; ++i) centres.push_back(0.5 * (b[i] + b[i + 1]));
  centres.push_back(b[n - 1] + 0.5 * (b[n - 1] - b[n - 2]));
  const double active = options.silence_threshold * percentile(o, 90.0);
  BeatTrack shifted;
  shifted.tempo = track.tempo;
  for (std::size_t i = 0; i < centres.size(); ++i) {
    const long centre = std::lround(centres[i] * fps);
    if (centre < 0 || centre > last) continue;
    long best = centre;
    for (long j = std::max(0L, centre - reach); j <= std::min(last, centre + reach); ++j)
      if (o[static_cast<std::size_t>(j)] > o[static_cast<std::size_t>(best)]) best = j;
    const bool edge = i == 0 || i + 1 == centres.size();
    if (edge && o[static_cast<std::size_t>(best)] < active) continue;
    const double t = refine_peak(o, static_cast<std::size_t>(best)) / fps;
    if (!shifted.beat_times_s.empty() && !(t > shifted.beat_times_s.back())) continue;
    shifted.beat_times_s.push_back(t);
    shifted.beat_strength.push_back(o[static_cast<std::size_t>(best)]);
  }
  finish_track(shifted, envelope, options);
  return shifted;
}

}  // namespace

BeatTrack track_beats(const OnsetEnvelope& envelope, const BeatOptions& options) {
  validate(options);
  validate_envelope(envelope);
  const TempoEstimate tempo = estimate_tempo(envelope, options.tempo);
  BeatTrack track = track_level(envelope, tempo, options);
  const bool hinted = options.tempo.tempo_hint_bpm > 0.0;
  if (options.metrical_check && !hinted)
    track = double_on_tie(envelope, lift_tatum(envelope, relative_level(envelope, track, options), options), options);
  if (options.rhythm_phase) track = pattern_phase(envelope, track, options);
  if (options.onset_start) move_to_onset_starts(track, envelope);
  return track;
}

BeatTrack track_beats(const OnsetEnvelope& envelope, const TempoEstimate& tempo, const BeatOptions& options) {
  validate(options);
  validate_envelope(envelope);
  BeatTrack track = track_level(envelope, tempo, options);
  if (options.rhythm_phase) track = pattern_phase(envelope, track, options);
  if (options.onset_start) move_to_onset_starts(track, envelope);
  return track;
}

namespace {

BeatTrack track_level(const OnsetEnvelope& envelope, const TempoEstimate& tempo, const BeatOptions& options) {
  BeatTrack track;
  track.tempo = tempo;
  const double fps = envelope.frames_per_s;
  const std::size_t n = envelope.values.size();
  if (n == 0 || !(tempo.tempo_bpm > 0.0)) return track;

  const std::vector<double> o = gaussian_smooth(envelope.values, options.onset_smoothing_s * fps);
  const double loud = percentile(o, 90.0);
  if (!(loud > 1e-9)) return track;

  // Where the music starts and ends: the first and last frames with a clearly non-silent onset strength.
  const double active = options.silence_threshold * loud;
  std::size_t first_active = 0, last_active = n - 1;
  while (first_active < n && o[first_active] < active) ++first_active;
  while (last_active > first_active && o[last_active] < active) --last_active;
  if (first_active >= n) return track;

  // Dynamic programming (Ellis 2007, eq. 3) with a time-varying target period.
  std::vector<double> period(n);
  for (std::size_t t = 0; t < n; ++t)
    period[t] = fps * kSecondsPerMinute / tempo.bpm_at(static_cast<double>(t) / fps);
  std::vector<double> cumulative(n, 0.0);
  std::vector<int> backlink(n, -1);
  const double max_period = *std::max_element(period.begin(), period.end());
  std::vector<double> log_interval(static_cast<std::size_t>(std::lround(2.0 * max_period)) + 2, 0.0);
  for (std::size_t d = 1; d < log_interval.size(); ++d) log_interval[d] = std::log(static_cast<double>(d));
  for (std::size_t t = 0; t < n; ++t) {
    const double p = period[t];
    const double log_p = std::log(p);
    const long lo = static_cast<long>(t) - static_cast<long>(std::lround(2.0 * p));
    const long hi = static_cast<long>(t) - static_cast<long>(std::lround(0.5 * p));
    double best = 0.0;  // a chain may start here (no predecessor) at no cost
    long arg = -1;
    for (long s = std::max(0L, lo); s <= hi; ++s) {
      const double r = log_interval[static_cast<std::size_t>(static_cast<long>(t) - s)] - log_p;
      const double c = cumulative[static_cast<std::size_t>(s)] - options.tightness * r * r;
      if (c > best) {
        best = c;
        arg = s;
      }
    }
    // Before the music starts no chain is linked (the first beat is then placed on the music).
    if (t < first_active) {
      best = 0.0;
      arg = -1;
    }
    cumulative[t] = o[t] + best;
    backlink[t] = static_cast<int>(arg);
  }
  // The last beat: the best cumulative score within one period of the end of the music.
  const std::size_t end_from =
      last_active > static_cast<std::size_t>(period[last_active]) ? last_active - static_cast<std::size_t>(period[last_active]) : 0;
  std::size_t last = end_from;
  for (std::size_t t = end_from; t <= std::min(n - 1, last_active + 2); ++t)
    if (cumulative[t] > cumulative[last]) last = t;
  const std::vector<int> frames = backtrack(backlink, static_cast<int>(last));

  // Drop beats in the silence before the music (a chain that started there) .
  const double margin = 0.5 * period[first_active];
  std::vector<double> times;
  for (const int frame : frames) {
    const auto f = static_cast<std::size_t>(frame);
    if (static_cast<double>(f) + margin < static_cast<double>(first_active)) continue;
    times.push_back(refine_peak(o, f) / fps);
    track.beat_strength.push_back(o[f]);
  }
  track.beat_times_s = std::move(times);
  finish_track(track, envelope, options);
  return track;
}

// The start of the onset at beat_s: from the largest flux within +-20 ms, back over the frames whose flux
// is at least kOnsetStartFraction of it (at most kOnsetStartMaxS). A beat whose rise spans at most one
// frame before its DP frame (a drum hit) stays where it is.
double onset_start_s(const std::vector<double>& values, double fps, double beat_s) {
  const long n = static_cast<long>(values.size());
  const long frame = std::lround(beat_s * fps);
  const long reach = std::max(1L, std::lround(0.02 * fps));
  const long max_back = std::lround(kOnsetStartMaxS * fps);
  long peak = std::clamp(frame, 0L, n - 1);
  for (long j = std::max(0L, frame - reach); j <= frame + reach && j < n; ++j)
    if (values[static_cast<std::size_t>(j)] > values[static_cast<std::size_t>(peak)]) peak = j;
  if (!(values[static_cast<std::size_t>(peak)] > 0.0)) return beat_s;  // no onset here: nothing to move to
  const double level = kOnsetStartFraction * values[static_cast<std::size_t>(peak)];
  long start = peak;
  while (start > 0 && peak - (start - 1) <= max_back && values[static_cast<std::size_t>(start - 1)] >= level) --start;
  return start < frame - 1 ? static_cast<double>(start) / fps : beat_s;
}

void move_to_onset_starts(BeatTrack& track, const OnsetEnvelope& envelope) {
  if (envelope.values.empty() || track.beat_times_s.empty()) return;
  std::size_t next_downbeat = 0;
  double previous = -std::numeric_limits<double>::infinity();
  for (double& t : track.beat_times_s) {
    const bool downbeat = next_downbeat < track.downbeat_times_s.size() && track.downbeat_times_s[next_downbeat] == t;
    // Never past the previous beat: beats stay strictly ascending.
    t = std::max(onset_start_s(envelope.values, envelope.frames_per_s, t), std::nextafter(previous, t));
    if (downbeat) track.downbeat_times_s[next_downbeat++] = t;
    previous = t;
  }
  track.tempo_bpm = tempo_from_beats(track.beat_times_s);
}

}  // namespace

std::vector<double> beat_periodicity(const std::vector<double>& o, double frames_per_s,
                                     const std::vector<double>& beat_times_s) {
  std::vector<double> out = beat_acf(o, frames_per_s, beat_times_s, true);
  for (double& v : out) v = std::clamp((v - kPeriodicityFloor) / (kPeriodicityFull - kPeriodicityFloor), 0.0, 1.0);
  return out;
}

Downbeats estimate_downbeats(const OnsetEnvelope& envelope, const std::vector<double>& beat_times_s) {
  validate_envelope(envelope);
  Downbeats out;
  const std::vector<double>& source = envelope.low_values.empty() ? envelope.values : envelope.low_values;
  const std::size_t nb = beat_times_s.size();
  if (nb < 8 || source.empty()) return out;
  const double fps = envelope.frames_per_s;
  const std::size_t frames = envelope.values.size();
  auto frame_of = [&](double t) {
    return static_cast<std::size_t>(std::clamp(std::lround(t * fps), 0L, static_cast<long>(frames)));
  };
  // Cue 1, bass onsets: bass onset strength at each beat (maximum within +-30 ms).
  const long reach = std::max(1L, std::lround(0.03 * fps));
  std::vector<double> bass(nb, 0.0);
  for (std::size_t i = 0; i < nb; ++i) bass[i] = envelope_peak_near(source, fps, beat_times_s[i], reach);
  // Cue 2, harmonic change: distance between the mean tonal band levels of the beat starting at beat i and
  // of the beat before it (chords change at bar starts; Goto & Muraoka 1999 use the same cue).
  std::vector<double> change(nb, 0.0);
  const auto bands = static_cast<std::size_t>(std::max(envelope.tonal_band_count, 0));
  if (bands > 0 && !envelope.tonal_levels.empty()) {
    std::vector<std::vector<double>> mean(nb, std::vector<double>(bands, 0.0));
    for (std::size_t i = 0; i < nb; ++i) {
      const std::size_t f0 = frame_of(beat_times_s[i]);
      const std::size_t f1 = i + 1 < nb ? frame_of(beat_times_s[i + 1]) : std::min(frames, f0 + (f0 - frame_of(beat_times_s[i - 1])));
      for (std::size_t f = f0; f < f1 && f < frames; ++f)
        for (std::size_t b = 0; b < bands; ++b) mean[i][b] += envelope.tonal_levels[f * bands + b];
      if (f1 > f0)
        for (double& v : mean[i]) v /= static_cast<double>(f1 - f0);
    }
    for (std::size_t i = 1; i < nb; ++i) {
      double d = 0.0, norm = 0.0;
      for (std::size_t b = 0; b < bands; ++b) {
        d += std::abs(mean[i][b] - mean[i - 1][b]);
        norm += mean[i][b] + mean[i - 1][b];
      }
      change[i] = norm > 0.0 ? d / norm : 0.0;
    }
    change[0] = change[1];
  }
  auto mean_of = [](const std::vector<double>& v) {
    double m = 0.0;
    for (double x : v) m += x;
    return m / static_cast<double>(v.size());
  };
  const double bass_mean = mean_of(bass), change_mean = mean_of(change);
  // Relative contrast of a cue on bar starts against the other beats (0 when the cue is absent).
  auto contrast = [&](const std::vector<double>& cue, double cue_mean, int meter, int phase) {
    if (!(cue_mean > 1e-12)) return 0.0;
    double on = 0.0, off = 0.0;
    int n_on = 0, n_off = 0;
    for (std::size_t i = 0; i < nb; ++i) {
      if ((i + static_cast<std::size_t>(meter - phase)) % static_cast<std::size_t>(meter) == 0) {
        on += cue[i];
        ++n_on;
      } else {
        off += cue[i];
        ++n_off;
      }
    }
    return (on / n_on - off / n_off) / cue_mean;
  };
  double best = -std::numeric_limits<double>::infinity();
  for (int meter : {4, 3}) {
    if (nb < static_cast<std::size_t>(2 * meter)) continue;
    for (int phase = 0; phase < meter; ++phase) {
      const double score = contrast(bass, bass_mean, meter, phase) + contrast(change, change_mean, meter, phase);
      if (score > best) {
        best = score;
        out.beats_per_bar = meter;
        out.downbeat_times_s.clear();
        for (std::size_t i = static_cast<std::size_t>(phase); i < nb; i += static_cast<std::size_t>(meter))
          out.downbeat_times_s.push_back(beat_times_s[i]);
      }
    }
  }
  out.confidence = std::max(0.0, best);
  return out;
}

}  // namespace cadence::audio
