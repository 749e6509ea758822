// One entry point for the rest of Cadence (synthesizer, report, CLI): decode a music file, compute its
// onset envelope, tempo, beats, downbeats, per-beat intensity and a waveform summary, streaming the file
// in blocks (memory does not grow with the file's length beyond the per-frame results).
#pragma once

#include <cstddef>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "audio/beats.h"
#include "audio/onset.h"
#include "audio/tempo.h"

namespace cadence::audio {

// Track confidence below which MusicAnalysis::warnings says "no steady beat" (docs/music-analysis.md).
constexpr double kNoSteadyBeatConfidence = 0.4;

struct AnalyzeOptions {
  OnsetOptions onset;
  BeatOptions beats;                     // beats.tempo holds min/max BPM and the hint
  double waveform_points_per_s = 100.0;  // waveform summary resolution, [1, 1000]
  double silence_dbfs = -90.0;           // peak level below which the file counts as silence
  bool sections = false;                 // also find the song's sections (structure.h, default options;
                                         // analyze_music decodes the file a second time for them)
};

// One section of a song (audio/structure.h finds them).
struct Section {
  double start_s = 0.0;              // the first section starts at 0, the last ends at the duration
  double end_s = 0.0;
  std::size_t first_beat = 0;        // index into the analysis' beats of the first beat inside it
  std::size_t beat_count = 0;
  int label = 0;                     // 0, 1, 2, ... in order of first appearance (0 = "A")
  int repeat_of = -1;                // index of the first section with this label; -1 for a first occurrence
};

// Display names of sections in order: the label's letter (0 = "A", ..., 25 = "Z", then "S26", ...) and
// one prime per earlier section with the same label (A, B, A', B', A'').
std::vector<std::string> section_names(const std::vector<Section>& sections);

// Peak envelope for drawing: peak[i] = max |x| over the samples of bucket i (bucket i covers
// [i, i + 1) / points_per_s seconds), full scale = 1.
struct WaveformSummary {
  double points_per_s = 0.0;
  std::vector<float> peak;
};

struct MusicAnalysis {
  double tempo_bpm = 0.0;                 // 0 for silence
  std::vector<double> beat_times_s;       // ascending, s
  std::vector<double> downbeat_times_s;   // bar starts, subset of beat_times_s; may be empty
  int beats_per_bar = 0;                  // 3 or 4 with downbeats, else 0
  std::vector<double> beat_strength;      // music intensity per beat in [0, 1] (onset strength at the
                                          // beat divided by the largest), same length as beat_times_s
  double confidence = 0.0;                // 0-1: how steady and clear the beat is (see beats.h); below
                                          // kNoSteadyBeatConfidence the warning "no steady beat" is given
  std::vector<double> beat_confidence;    // 0-1 per beat, same length as beat_times_s (see beats.h)
  std::vector<double> tempo_curve_times_s;  // local tempo curve (see tempo.h)
  std::vector<double> tempo_curve_bpm;
  double duration_s = 0.0;
  double sample_rate_hz = 0.0;            // of the file
  int channels = 0;                       // of the file
  std::string format;                     // libsndfile's description of the file format
  OnsetEnvelope envelope;                 // the onset envelope the beats were tracked on
  WaveformSummary waveform;
  std::vector<Section> sections;          // with AnalyzeOptions::sections: cover [0, duration_s) in order
                                          // (one section without beats); else empty
  std::vector<std::string> warnings;      // e.g. "song.wav: silent (peak -inf dBFS): no tempo, no beats"
};

// Throws IoError (decoding, see audio_file.h) or ParameterError (options). Silence is not an error.
MusicAnalysis analyze_music(const std::filesystem::path& path, const AnalyzeOptions& options = {});

// The same on samples already in memory (tests, synthesized music). name prefixes the warnings.
MusicAnalysis analyze_samples(std::span<const float> mono, double sample_rate_hz,
                              const AnalyzeOptions& options = {}, const std::string& name = "samples");

}  // namespace cadence::audio
