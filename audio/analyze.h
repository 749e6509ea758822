// One entry point for the rest of Cadence (synthesizer, report, CLI): decode a music file, compute its
// onset envelope, tempo, beats, downbeats, per-beat intensity and a waveform summary, streaming the file
// in blocks (memory does not grow with the file's length beyond the per-frame results).
#pragma once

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
};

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
  std::vector<std::string> warnings;      // e.g. "song.wav: silent (peak -inf dBFS): no tempo, no beats"
};

// Throws IoError (decoding, see audio_file.h) or ParameterError (options). Silence is not an error.
MusicAnalysis analyze_music(const std::filesystem::path& path, const AnalyzeOptions& options = {});

// The same on samples already in memory (tests, synthesized music). name prefixes the warnings.
MusicAnalysis analyze_samples(std::span<const float> mono, double sample_rate_hz,
                              const AnalyzeOptions& options = {}, const std::string& name = "samples");

}  // namespace cadence::audio
