// Music structure: sections of a song from the self-similarity of beat-synchronous features.
//
// Pipeline (parameters in StructureOptions; figures and the parameter choice: docs/music-structure.md):
//   1. frame features from the STFT (stft.h, Hann window of ~window_s rounded to a power of two, hop
//      round(rate / frames_per_s)): a 12-bin chroma (power of the bins between chroma_min_hz and
//      chroma_max_hz, each bin added to its nearest pitch class) and log-mel band energies (mel_bands
//      triangular bands between mel_min_hz and mel_max_hz, dB);
//   2. beat-synchronous aggregation: the mean of the frames inside each beat interval [b_i, b_i+1)
//      (Bartsch & Wakefield 2005; McFee & Ellis 2014 use the same beat-level units). Three feature
//      groups per beat: chroma (log-compressed, L2-normalized), timbre (DCT-II of the log-mel bands, the
//      first timbre_coefficients, i.e. MFCC-like, each coefficient z-scored over the song) and rhythm
//      (the autocorrelation of the onset envelope in a rhythm_window_s Hann window centred on the beat,
//      at log-spaced lags between rhythm_min_lag_s and rhythm_max_lag_s: a local tempogram after Grosche,
//      Mueller & Kurth 2010, so a change of tempo is a change of feature even when the beats themselves
//      are followed);
//   3. one self-similarity matrix (beats x beats): per group the cosine similarity, z-scored over the
//      matrix, then the weighted mean of the groups (chroma_weight, timbre_weight, rhythm_weight);
//   4. Foote (2000) novelty: a Gaussian-tapered checkerboard kernel of half width kernel_bars bars slid
//      along the diagonal; novelty[i] = (weighted mean similarity inside the two blocks before and after
//      beat i) - (weighted mean across them), in standard deviations of the matrix. Departure from the
//      paper: near the ends of the song each quadrant is averaged over its part inside the matrix, so
//      the value keeps its meaning instead of fading to zero;
//   5. boundaries: novelty peaks that are the largest within min_section_bars bars on either side and at
//      least min_novelty, each snapped to the nearest bar start (downbeat; the nearest beat without
//      downbeats), at least min_section_bars bars from the song's first and last beat and from each other;
//   6. labels: sections i < j are the same material when the mean similarity of their block (i, j) is
//      within repeat_tolerance of the mean of their own blocks (i, i) and (j, j) (diagonals left out); a
//      section takes the label of the most similar such section before it, else a new label. Labels count
//      from 0 in order of first appearance (0 = "A"). Two neighbouring sections with the same label are
//      one section (their boundary is dropped and the sections are labelled again): a boundary is a
//      change of material, not the restart of a phrase.
// Deliberate simplifications: no time-delay embedding and no spectral clustering (McFee & Ellis 2014's
// Laplacian segmentation); the novelty kernel works at one scale.
#pragma once

#include <cstddef>
#include <filesystem>
#include <memory>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "audio/analyze.h"
#include "audio/onset.h"

namespace cadence::audio {

struct StructureOptions {
  double window_s = 0.186;           // STFT window in s, rounded to the nearest power-of-two size, [0.02, 0.75]
  double frames_per_s = 20.0;        // feature frame rate, [2, 200]; the hop must not exceed the window
  double chroma_min_hz = 100.0;      // chroma frequency range, Hz, 0 < min < max
  double chroma_max_hz = 2100.0;
  int mel_bands = 40;                // [4, 128]
  double mel_min_hz = 40.0;          // log-mel range, Hz, 0 < min < max
  double mel_max_hz = 8000.0;        // capped at 0.5 * sample rate
  int timbre_coefficients = 13;      // DCT coefficients kept, [1, mel_bands]
  double rhythm_window_s = 4.0;      // tempogram window, s, [1, 20]
  double rhythm_min_lag_s = 0.15;    // tempogram lags, s, 0 < min < max <= rhythm_window_s / 2
  double rhythm_max_lag_s = 1.6;
  int rhythm_lags_per_octave = 12;   // [2, 48]
  double chroma_weight = 1.0;        // group weights in the similarity matrix, >= 0, not all 0
  double timbre_weight = 1.0;
  double rhythm_weight = 1.0;
  double kernel_bars = 4.0;          // checkerboard half width in bars, [0.5, 32]
  double min_section_bars = 2.0;     // shortest section, bars, [0.5, 64]
  double min_novelty = 0.8;          // smallest novelty peak kept, standard deviations of the matrix, >= 0
  double repeat_tolerance = 0.5;     // see 6., standard deviations of the matrix, >= 0
  int default_beats_per_bar = 4;     // bar length when the analysis has no downbeats, [1, 16]
};

// Frame-level features: row f belongs to time f / frames_per_s (the STFT framing of stft.h).
struct StructureFrames {
  double frames_per_s = 0.0;         // actual frame rate (sample rate / hop)
  Eigen::MatrixXf chroma;            // frames x 12 (C, C#, ..., B), power, >= 0
  Eigen::MatrixXf log_mel;           // frames x mel_bands, dB (floored at -100 dB)
};

// Beat-synchronous features: row i belongs to the beat interval starting at beat_times_s[i].
struct BeatFeatures {
  std::vector<double> beat_times_s;  // ascending, s
  Eigen::MatrixXd chroma;            // beats x 12, unit rows (zero rows in silence)
  Eigen::MatrixXd timbre;            // beats x timbre_coefficients, each column z-scored
  Eigen::MatrixXd rhythm;            // beats x lags, mean-removed unit rows (zero rows without onsets)
};

// Section: audio/analyze.h (MusicAnalysis::sections holds the same).
struct MusicStructure {
  std::vector<Section> sections;        // cover [0, duration_s) without gap; one section if nothing is found
  std::vector<double> boundary_times_s; // starts of sections 1.. (bar starts), ascending
  std::vector<double> novelty;          // per beat (see 4.), same length as the analysis' beats
  std::vector<double> novelty_times_s;  // the beat times the novelty belongs to
};

// Throws ParameterError naming the option when one is out of range.
void validate_structure_options(const StructureOptions& options);

// Streaming frame features: push() mono blocks of any size, then finish() once.
// Throws ParameterError for bad options or a sample rate outside 8-192 kHz.
class StructureFeatureProcessor {
public:
  StructureFeatureProcessor(double sample_rate_hz, const StructureOptions& options = {});
  ~StructureFeatureProcessor();
  StructureFeatureProcessor(const StructureFeatureProcessor&) = delete;
  StructureFeatureProcessor& operator=(const StructureFeatureProcessor&) = delete;

  void push(std::span<const float> mono);
  StructureFrames finish();

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Step 2. beat_times_s ascending; envelope is the onset envelope the beats came from (its values feed
// the rhythm group; an empty envelope gives zero rhythm rows). duration_s ends the last beat interval.
BeatFeatures beat_sync_features(const StructureFrames& frames, const OnsetEnvelope& envelope,
                                const std::vector<double>& beat_times_s, double duration_s,
                                const StructureOptions& options = {});

// Step 3: beats x beats, symmetric.
Eigen::MatrixXd self_similarity(const BeatFeatures& features, const StructureOptions& options = {});

// Step 4 on any square similarity matrix; half_width_beats >= 1. Returns one value per row.
std::vector<double> checkerboard_novelty(const Eigen::MatrixXd& similarity, int half_width_beats);

// Steps 4-6 from a similarity matrix over the analysis' beats (similarity.rows() == beats).
MusicStructure segment_structure(const Eigen::MatrixXd& similarity, const MusicAnalysis& analysis,
                                 const StructureOptions& options = {});

// The whole pipeline on samples already in memory; analysis is analyze_samples() of the same samples
// (its beats, downbeats, envelope and duration are used). No beats (silence): one section, no novelty.
MusicStructure analyze_structure(std::span<const float> mono, double sample_rate_hz, const MusicAnalysis& analysis,
                                 const StructureOptions& options = {});

// The same on a file, decoded block by block (the file is read again). Throws IoError as audio_file.h.
MusicStructure analyze_structure_file(const std::filesystem::path& path, const MusicAnalysis& analysis,
                                      const StructureOptions& options = {});

}  // namespace cadence::audio
