// libFuzzer target for the audio path: any input is decoded from memory through libsndfile's virtual I/O
// (read_audio_memory_blocks) and either throws cadence::Error or decodes; what decodes is analyzed
// (analyze_samples, with the song's sections as `cadence dance` asks for them). Never a crash, hang or
// sanitizer report; the analysis must be self-consistent: as many strengths and confidences as beats,
// ascending finite beats inside the audio, confidences in [0, 1], sections covering the audio in order
// over the beats, each repeating only an earlier one.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <span>
#include <vector>

#include "audio/analyze.h"
#include "audio/audio_file.h"
#include "core/error.h"

namespace {

[[noreturn]] void finding(const char* what) {
  std::fprintf(stderr, "fuzz_audio finding: %s\n", what);
  std::abort();
}

// A header may announce hours of audio in a few bytes; analysis of more than this is left out (decoding
// still runs to the end) so that one input stays well inside libFuzzer's timeout.
constexpr std::size_t kMaxAnalyzedSamples = 4 * 48000;

void check(const cadence::audio::MusicAnalysis& a, double duration_s) {
  const std::size_t n = a.beat_times_s.size();
  if (a.beat_strength.size() != n || a.beat_confidence.size() != n) finding("per-beat vectors differ in length");
  if (!std::isfinite(a.tempo_bpm) || a.tempo_bpm < 0.0) finding("tempo not finite or negative");
  if (!(a.confidence >= 0.0 && a.confidence <= 1.0)) finding("confidence outside [0, 1]");
  for (std::size_t i = 0; i < n; ++i) {
    const double t = a.beat_times_s[i];
    if (!std::isfinite(t) || t < -0.1 || t > duration_s + 0.1) finding("beat outside the audio");
    if (i > 0 && !(t > a.beat_times_s[i - 1])) finding("beats not ascending");
    if (!(a.beat_confidence[i] >= 0.0 && a.beat_confidence[i] <= 1.0)) finding("beat confidence outside [0, 1]");
  }
  if (a.sections.empty()) finding("no section");
  double start_s = 0.0;
  std::size_t next_beat = 0;
  for (std::size_t i = 0; i < a.sections.size(); ++i) {
    const cadence::audio::Section& s = a.sections[i];
    if (!(s.start_s == start_s && s.end_s >= s.start_s)) finding("sections do not cover the audio in order");
    if (s.first_beat < next_beat || s.first_beat + s.beat_count > n) finding("section beats out of order or range");
    if (s.repeat_of < -1 || s.repeat_of >= static_cast<int>(i)) finding("section repeats no earlier section");
    start_s = s.end_s;
    next_beat = s.first_beat + s.beat_count;
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::vector<float> mono;
  cadence::audio::AudioInfo info;
  try {
    info = cadence::audio::read_audio_memory_blocks(
        std::span<const std::uint8_t>(data, size), "fuzz.audio",
        [&](std::span<const float> block) {
          const std::size_t room = kMaxAnalyzedSamples - mono.size();
          mono.insert(mono.end(), block.begin(), block.begin() + static_cast<std::ptrdiff_t>(std::min(room, block.size())));
        },
        4096);
  } catch (const cadence::Error&) {
    return 0;  // rejected with a message: the expected outcome for most inputs
  }
  if (!(info.sample_rate_hz >= cadence::audio::kMinSampleRateHz && info.sample_rate_hz <= cadence::audio::kMaxSampleRateHz))
    finding("decoded with a sample rate outside the supported range");
  for (float x : mono)
    if (!std::isfinite(x)) finding("non-finite decoded sample");
  cadence::audio::AnalyzeOptions options;
  options.sections = true;
  const auto a = cadence::audio::analyze_samples(mono, info.sample_rate_hz, options, "fuzz.audio");
  check(a, static_cast<double>(mono.size()) / info.sample_rate_hz);
  return 0;
}
