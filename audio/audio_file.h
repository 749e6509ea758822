// Audio decoding with libsndfile: WAV (8/16/24/32-bit PCM, float), FLAC, Ogg Vorbis, Opus and MP3 where
// the installed libsndfile supports them; any channel count, mixed to mono; sample rates 8-192 kHz.
//
// Files are read in blocks, so memory stays bounded whatever the duration: read_audio_blocks() hands the
// mono mix to a sink block by block and never holds the whole file.
//
// Errors: IoError whose message starts with the path and says why, e.g.
//   "song.wav: cannot open: File contains data in an unknown format."
//   "song.wav: no audio frames (empty file)"
//   "song.wav: truncated: header announces 441000 frames, only 220500 could be decoded"
//   "song.wav: sample rate 4000 Hz is outside the supported 8000-192000 Hz"
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <span>
#include <string>
#include <vector>

namespace cadence::audio {

constexpr double kMinSampleRateHz = 8000.0;
constexpr double kMaxSampleRateHz = 192000.0;

struct AudioInfo {
  double sample_rate_hz = 0.0;  // samples per second per channel, in [8000, 192000]
  int channels = 0;             // >= 1, as stored in the file (the mix is always mono)
  std::int64_t frames = 0;      // samples per channel actually decoded (probe: as announced by the header)
  double duration_s = 0.0;      // frames / sample_rate_hz
  std::string format;           // libsndfile's description, e.g. "WAV (Microsoft) / Signed 16 bit PCM"
};

// Reads the header only. Throws IoError (unreadable, unsupported, empty, bad sample rate).
AudioInfo probe_audio(const std::filesystem::path& path);

// Called with consecutive blocks of the mono mix (mean of the channels, full scale = 1.0).
using MonoBlockSink = std::function<void(std::span<const float> mono_block)>;

// Decodes the whole file block by block (block_frames samples per channel per block, > 0) and passes
// the mono mix to sink. Returns the info with frames = frames decoded. Throws IoError as above, also when
// fewer frames than announced could be decoded (truncated file); throws ParameterError for block_frames 0.
AudioInfo read_audio_blocks(const std::filesystem::path& path, const MonoBlockSink& sink,
                            std::size_t block_frames = 16384);

// The same on a file's bytes already in memory (libsndfile virtual I/O; e.g. the fuzzer, network input);
// name stands for the path in the messages. Throws IoError / ParameterError as read_audio_blocks.
AudioInfo read_audio_memory_blocks(std::span<const std::uint8_t> bytes, const std::string& name,
                                   const MonoBlockSink& sink, std::size_t block_frames = 16384);

struct MonoAudio {
  std::vector<float> samples;   // the mono mix, full scale = 1.0
  double sample_rate_hz = 0.0;
  int source_channels = 0;      // channels in the file before mixing
};

// Whole file in memory (convenient for short files and tests). Same errors as read_audio_blocks().
MonoAudio read_audio_mono(const std::filesystem::path& path);

// Writes a 16-bit PCM WAV (mono, or the same samples on `channels` channels) atomically. For tests,
// benchmarks and examples. Throws IoError on failure, ParameterError for a bad rate or channel count.
void write_wav_pcm16(const std::filesystem::path& path, std::span<const float> mono, double sample_rate_hz,
                     int channels = 1);

}  // namespace cadence::audio
