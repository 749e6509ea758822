#include "audio/analyze.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>

#include "audio/audio_file.h"
#include "audio/structure.h"
#include "core/error.h"

namespace cadence::audio {
namespace {

void validate(const AnalyzeOptions& o) {
  if (!(o.waveform_points_per_s >= 1.0 && o.waveform_points_per_s <= 1000.0))
    throw ParameterError("analyze: waveform_points_per_s=" + std::to_string(o.waveform_points_per_s) +
                         " must be in [1, 1000]");
  if (!(o.silence_dbfs < 0.0))
    throw ParameterError("analyze: silence_dbfs=" + std::to_string(o.silence_dbfs) + " must be < 0");
}

// Accumulates the peak envelope while the samples stream past.
class WaveformAccumulator {
public:
  WaveformAccumulator(double sample_rate_hz, double points_per_s) : rate_(sample_rate_hz) {
    summary_.points_per_s = points_per_s;
  }
  void push(std::span<const float> block) {
    for (float x : block) {
      // Bucket i holds the samples s with floor(s * points_per_s / rate) == i.
      if (index_ >= next_boundary_) {
        summary_.peak.push_back(0.0f);
        next_boundary_ = static_cast<std::size_t>(std::ceil(static_cast<double>(summary_.peak.size()) * rate_ / summary_.points_per_s));
      }
      const float a = std::abs(x);
      float& bucket = summary_.peak.back();
      bucket = std::max(bucket, a);
      ++index_;
    }
  }
  WaveformSummary take() { return std::move(summary_); }
  float peak() const {
    return summary_.peak.empty() ? 0.0f : *std::max_element(summary_.peak.begin(), summary_.peak.end());
  }

private:
  double rate_;
  WaveformSummary summary_;
  std::size_t index_ = 0;
  std::size_t next_boundary_ = 0;
};

void finish_analysis(MusicAnalysis& out, OnsetProcessor& onset, WaveformAccumulator& wave,
                     const AnalyzeOptions& options, const std::string& name) {
  out.envelope = onset.finish();
  const float peak = wave.peak();
  out.waveform = wave.take();
  const double peak_dbfs = peak > 0.0f ? 20.0 * std::log10(static_cast<double>(peak)) : -1000.0;
  if (peak_dbfs < options.silence_dbfs) {
    std::ostringstream msg;
    msg << name << ": silent (peak ";
    if (peak > 0.0f) msg << peak_dbfs << " dBFS";
    else msg << "-inf dBFS";
    msg << "): no tempo, no beats";
    out.warnings.push_back(msg.str());
    std::fill(out.envelope.values.begin(), out.envelope.values.end(), 0.0);
    for (std::vector<double>* band : {&out.envelope.low_values, &out.envelope.mid_values, &out.envelope.high_values})
      std::fill(band->begin(), band->end(), 0.0);
    out.warnings.push_back(name + ": no steady beat (confidence 0.00)");
    return;
  }
  const BeatTrack track = track_beats(out.envelope, options.beats);
  out.tempo_bpm = track.tempo_bpm;
  out.beat_times_s = track.beat_times_s;
  out.downbeat_times_s = track.downbeat_times_s;
  out.beats_per_bar = track.beats_per_bar;
  out.tempo_curve_times_s = track.tempo.curve_times_s;
  out.tempo_curve_bpm = track.tempo.curve_bpm;
  const double strongest =
      track.beat_strength.empty() ? 0.0 : *std::max_element(track.beat_strength.begin(), track.beat_strength.end());
  for (double s : track.beat_strength) out.beat_strength.push_back(strongest > 0.0 ? s / strongest : 0.0);
  out.confidence = track.confidence;
  out.beat_confidence = track.beat_confidence;
  if (out.beat_times_s.empty())
    out.warnings.push_back(name + ": no periodic onsets found: no tempo, no beats");
  if (out.confidence < kNoSteadyBeatConfidence) {
    std::ostringstream msg;
    msg << name << ": no steady beat (confidence " << std::fixed << std::setprecision(2) << out.confidence
        << "): the beats are a guess";
    out.warnings.push_back(msg.str());
  }
}

}  // namespace

std::vector<std::string> section_names(const std::vector<Section>& sections) {
  std::vector<std::string> names;
  std::vector<int> seen;
  for (const Section& s : sections) {
    const std::size_t label = static_cast<std::size_t>(std::max(s.label, 0));
    if (seen.size() <= label) seen.resize(label + 1, 0);
    std::string name(1, label < 26 ? static_cast<char>('A' + label) : 'S');
    if (label >= 26) name += std::to_string(label);
    name.append(static_cast<std::size_t>(seen[label]++), '\'');
    names.push_back(std::move(name));
  }
  return names;
}

MusicAnalysis analyze_music(const std::filesystem::path& path, const AnalyzeOptions& options) {
  validate(options);
  const AudioInfo probe = probe_audio(path);
  MusicAnalysis out;
  OnsetProcessor onset(probe.sample_rate_hz, options.onset);
  WaveformAccumulator wave(probe.sample_rate_hz, options.waveform_points_per_s);
  const AudioInfo info = read_audio_blocks(path, [&](std::span<const float> block) {
    onset.push(block);
    wave.push(block);
  });
  out.duration_s = info.duration_s;
  out.sample_rate_hz = info.sample_rate_hz;
  out.channels = info.channels;
  out.format = info.format;
  finish_analysis(out, onset, wave, options, path.string());
  if (options.sections) out.sections = analyze_structure_file(path, out).sections;
  return out;
}

MusicAnalysis analyze_samples(std::span<const float> mono, double sample_rate_hz, const AnalyzeOptions& options,
                              const std::string& name) {
  validate(options);
  MusicAnalysis out;
  OnsetProcessor onset(sample_rate_hz, options.onset);
  WaveformAccumulator wave(sample_rate_hz, options.waveform_points_per_s);
  onset.push(mono);
  wave.push(mono);
  out.duration_s = static_cast<double>(mono.size()) / sample_rate_hz;
  out.sample_rate_hz = sample_rate_hz;
  out.channels = 1;
  out.format = "samples";
  finish_analysis(out, onset, wave, options, name);
  if (options.sections) out.sections = analyze_structure(mono, sample_rate_hz, out).sections;
  return out;
}

}  // namespace cadence::audio
