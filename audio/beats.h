// Beat tracking by dynamic programming (Ellis, "Beat tracking by dynamic programming", J. New Music
// Research 36(1), 2007), globally optimal given the onset envelope and a tempo curve.
//
//   C(t) = O(t) + max_{d in [p(t)/2, 2 p(t)]} [ C(t - d) - tightness * log(d / p(t))^2 ]
//
// O is the onset envelope, p(t) the local beat period in frames from the local tempo curve
// (TempoEstimate::curve_bpm). Departure from Ellis 2007: the target period varies with time (the paper uses
// one global period), so the tracker follows tempo changes within a beat or two of the curve. The beat
// sequence is backtracked from the best-scoring beat near the end; beats before the music starts (first
// frame whose onset strength exceeds silence_threshold times its median over active frames) and after it
// ends are removed, so the first beat falls on the first beat-like onset, not seconds later.
//
// Metrical level (track_beats without a given tempo and without a hint; thresholds and figures in
// docs/music-analysis.md): the midpoint ratio of the first track (mean onset strength at the midpoints
// between beats over that at the beats) picks the relatives worth a try. Empty midpoints mean a tatum or a
// dotted / triplet relative of the beat, so the DP runs again at 3/2, 3/4, 4/3, 2/3 and 3 times the tempo
// curve; filled midpoints mean a strong subdivision, so the double is tried. A relative qualifies when its
// beats are periodic, land on onsets about as strong, and (non-binary ones) have filled midpoints; the
// qualifying level nearest the prior centre wins. Departure from Ellis 2007 (one prior-weighted tempo): the
// level is chosen from on-beat vs midpoint evidence in the spirit of Klapuri, Eronen & Astola, IEEE TASLP
// 14(1), 2006 (tatum / tactus / measure); the prior still breaks ties between octaves.
//
// Metrical check (after the above): the tracked level is the tatum,
// not the beat, when the midpoints between its beats carry almost no onsets (< 10 % of the beats') and its
// beats alternate strong/weak (even and odd beats differ by > 15 % in summed onset strength, full band or
// bass band). Then every other beat is kept, on the phase
// with the stronger bass-band onsets (bass notes and kick drums mark beats), and the tempo is halved.
// Not when the bass groups the beats in threes (bass accent contrast at a period of 3 beats >= 0.5 and
// twice that at 2): the level is then the beat of a triple meter (Klapuri et al.'s measure level).
// Departure from Ellis 2007, who leaves the metrical level to the tempo prior alone.
//
// Metrical tie (after the metrical check): the level twice as fast is a real tie with the tracked one when
// its midpoints (the quarter points of the tracked beats, the stronger of the two per beat) carry at least
// 0.9 times the onset strength at the tracked midpoints and at least twice that at the eighth points
// between them, and the tracked midpoints are not empty (>= 0.25 of the beats'). Then the prior breaks the
// tie: the double is taken (the DP run again at twice the tempo curve) when it is nearer the prior centre
// and periodic. The evidence is the hierarchy of onset strength at the beats, the midpoints and the
// quarter points (Klapuri, Eronen & Astola 2006's tactus above the tatum); a 90 BPM track whose midpoints
// and quarter points are equally filled is 180 BPM with 8th notes as much as 90 with 16ths.
//
// Rhythm-pattern phase (after the metrical level, before the onset start; audio/rhythm_pattern.h): the beats
// are moved half a beat (to the midpoints between them) when the learned bar patterns of onsets in three
// bands fit the shifted beats better, by a mean log-likelihood per beat of more than kRhythmPhaseMargin, than
// the beats as tracked. Departure from Ellis 2007, whose phase is wherever the onsets are strongest: an
// off-beat skank or hat louder than the kick pulls the DP half a beat late.
//
// Onset start (last, after the level is chosen): each beat moves back to the start of its onset's rise, the
// first frame whose raw onset strength is at least half the onset's peak (within 80 ms). A drum hit rises
// within a frame and stays on its peak; a bowed or swelling note, whose flux is spread over its slow attack,
// gets its beat where the note begins rather than part-way up the attack, which is where a listener (and the
// score) puts it. Departure from Ellis 2007, whose beats sit on the envelope's maxima. Confidence, strength
// and the level decisions are measured at the peaks.
//
// Downbeats: the meter (3 or 4 beats per bar) and bar phase that maximize the summed relative contrast, on
// bar starts versus the other beats, of two cues: bass-band onset strength (OnsetEnvelope::low_values,
// else values) and harmonic change between consecutive beats (OnsetEnvelope::tonal_levels, if present);
// reported only when that contrast is clear (downbeat_confidence >= min_downbeat_confidence).
#pragma once

#include <vector>

#include "audio/onset.h"
#include "audio/rhythm_pattern.h"
#include "audio/tempo.h"

namespace cadence::audio {

struct BeatOptions {
  TempoOptions tempo;                     // used when track_beats estimates the tempo itself
  double tightness = 100.0;               // Ellis' alpha: cost of period deviation, > 0
  double onset_smoothing_s = 0.02;        // Gaussian smoothing of O before the DP (std, s), >= 0
  double silence_threshold = 0.1;         // see above; in (0, 1)
  bool downbeats = true;                  // estimate bar starts
  bool metrical_check = true;             // halve a tatum-level track (see above)
  bool onset_start = true;                // report beats at the start of their onsets' rise (see above)
  bool rhythm_phase = true;               // the rhythm-pattern phase decision (see above)
  std::vector<RhythmPattern> rhythm_patterns;  // its patterns; empty: learned_rhythm_patterns(). Each
                                          // needs beats_per_bar 3 or 4, positions() x kPatternBands
                                          // finite means and finite variances > 0 (else ParameterError)
  double min_downbeat_confidence = 0.1;   // relative contrast needed to report downbeats, >= 0
};

struct BeatTrack {
  double tempo_bpm = 0.0;                 // refined by tempo_from_beats (0 without beats)
  std::vector<double> beat_times_s;       // ascending, s from the start of the envelope
  std::vector<double> beat_strength;      // onset strength at each beat (smoothed O), same length
  std::vector<double> downbeat_times_s;   // bar starts (subset of beat_times_s), may be empty
  int beats_per_bar = 0;                  // 3 or 4 when downbeats were found, else 0
  double downbeat_confidence = 0.0;       // relative contrast of the chosen meter and phase
  double confidence = 0.0;                // 0-1, median of beat_confidence (0 without beats)
  std::vector<double> beat_confidence;    // 0-1 per beat: periodicity of O around the beat (see below)
  TempoEstimate tempo;                    // the tempo estimate the tracker followed
};

// Estimates the tempo (options.tempo) and tracks beats. Silence: tempo 0, no beats, no exception.
// Throws ParameterError for bad options or an invalid envelope.
BeatTrack track_beats(const OnsetEnvelope& envelope, const BeatOptions& options = {});

// Tracks beats following a given tempo estimate (e.g. computed once and reused): no metrical level
// decisions, but the rhythm-pattern phase and the onset start as above.
BeatTrack track_beats(const OnsetEnvelope& envelope, const TempoEstimate& tempo, const BeatOptions& options);

// Periodicity of the (smoothed) onset envelope o around each beat: the normalized autocorrelation, over
// the frames from four beats before to four beats after, at the beat's own period (mean of its two
// inter-beat intervals, best lag within +-2 frames), mapped linearly from [kPeriodicityFloor,
// kPeriodicityFull] to [0, 1]. Aperiodic envelopes (noise, a steady tone) sit near 0; music with a beat
// near 1. Figures: docs/music-analysis.md ("Confidence").
constexpr double kPeriodicityFloor = 0.10;
constexpr double kPeriodicityFull = 0.40;
std::vector<double> beat_periodicity(const std::vector<double>& o, double frames_per_s,
                                     const std::vector<double>& beat_times_s);

// Margin (mean log-likelihood per beat, rhythm_pattern.h) by which the half-beat-shifted beats must fit the
// learned patterns better before the beats are moved. Chosen on the tuning half of audio-dev2 by
// leave-one-file-out (docs/music-analysis.md, "Rhythm patterns").
constexpr double kRhythmPhaseMargin = 1.0;

struct Downbeats {
  std::vector<double> downbeat_times_s;
  int beats_per_bar = 0;
  double confidence = 0.0;
};

// Bar starts for given beats (see above); empty if fewer than two bars of beats.
Downbeats estimate_downbeats(const OnsetEnvelope& envelope, const std::vector<double>& beat_times_s);

}  // namespace cadence::audio
