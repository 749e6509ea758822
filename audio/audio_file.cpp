#include "audio/audio_file.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <utility>
#include <memory>
#include <sstream>

#include <sndfile.h>

#include "core/atomic_file.h"
#include "core/error.h"

namespace cadence::audio {
namespace {

struct SndfileCloser {
  void operator()(SNDFILE* file) const { sf_close(file); }
};
using SndfilePtr = std::unique_ptr<SNDFILE, SndfileCloser>;

// libsndfile virtual I/O over bytes in memory: MemoryView reads a caller's bytes, MemoryFile is a growable
// buffer written to (so a WAV can then be written atomically). The length / seek / read / tell callbacks
// are the same for both.
struct MemoryView {
  std::span<const std::uint8_t> bytes;
  sf_count_t position = 0;
};
struct MemoryFile {
  std::vector<char> bytes;
  sf_count_t position = 0;
};

template <class Memory>
sf_count_t mem_length(void* user) {
  return static_cast<sf_count_t>(static_cast<Memory*>(user)->bytes.size());
}
template <class Memory>
sf_count_t mem_seek(sf_count_t offset, int whence, void* user) {
  auto* f = static_cast<Memory*>(user);
  sf_count_t base = 0;
  if (whence == SEEK_CUR) base = f->position;
  if (whence == SEEK_END) base = static_cast<sf_count_t>(f->bytes.size());
  f->position = std::max<sf_count_t>(0, base + offset);
  return f->position;
}
template <class Memory>
sf_count_t mem_read(void* ptr, sf_count_t count, void* user) {
  auto* f = static_cast<Memory*>(user);
  const auto size = static_cast<sf_count_t>(f->bytes.size());
  const sf_count_t n = std::max<sf_count_t>(0, std::min(count, size - f->position));
  if (n > 0) std::memcpy(ptr, f->bytes.data() + f->position, static_cast<std::size_t>(n));
  f->position += n;
  return n;
}
template <class Memory>
sf_count_t mem_tell(void* user) {
  return static_cast<Memory*>(user)->position;
}

std::string describe_format(int format) {
  SF_FORMAT_INFO major{};
  major.format = format & SF_FORMAT_TYPEMASK;
  SF_FORMAT_INFO sub{};
  sub.format = format & SF_FORMAT_SUBMASK;
  std::string out;
  if (sf_command(nullptr, SFC_GET_FORMAT_INFO, &major, sizeof(major)) == 0 && major.name) out = major.name;
  if (sf_command(nullptr, SFC_GET_FORMAT_INFO, &sub, sizeof(sub)) == 0 && sub.name) {
    if (!out.empty()) out += " / ";
    out += sub.name;
  }
  return out;
}

// Checks what libsndfile read from a header and fills out; throws IoError naming the file.
void check_info(const SF_INFO& info, const std::string& name, AudioInfo& out) {
  if (info.channels < 1) throw IoError(name + ": invalid channel count " + std::to_string(info.channels));
  const double rate = static_cast<double>(info.samplerate);
  if (rate < kMinSampleRateHz || rate > kMaxSampleRateHz) {
    std::ostringstream msg;
    msg << name << ": sample rate " << info.samplerate << " Hz is outside the supported " << kMinSampleRateHz
        << "-" << kMaxSampleRateHz << " Hz";
    throw IoError(msg.str());
  }
  if (info.frames <= 0) throw IoError(name + ": no audio frames (empty file)");
  out.sample_rate_hz = rate;
  out.channels = info.channels;
  out.frames = static_cast<std::int64_t>(info.frames);
  out.duration_s = static_cast<double>(info.frames) / rate;
  out.format = describe_format(info.format);
}

// Opens and validates; the caller owns the handle.
SndfilePtr open_checked(const std::filesystem::path& path, SF_INFO& info, AudioInfo& out) {
  const std::string name = path.string();
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw IoError(name + ": cannot open: no such file");
  if (std::filesystem::is_directory(path, ec)) throw IoError(name + ": cannot open: is a directory");
  if (std::filesystem::file_size(path, ec) == 0 && !ec) throw IoError(name + ": no audio frames (empty file)");
  info = SF_INFO{};
  SndfilePtr file(sf_open(name.c_str(), SFM_READ, &info));
  if (!file) throw IoError(name + ": cannot open: " + sf_strerror(nullptr));
  check_info(info, name, out);
  return file;
}

// libsndfile silently shortens a WAV whose data chunk runs past the end of the file; its log then reads
// "data : 44100 (should be 22006)". Sizes 0 and 0xFFFFFFFF are placeholders of streaming writers, not
// truncation. Returns the announced and the available byte counts, or {0, 0} if not truncated.
std::pair<long long, long long> logged_truncation(SNDFILE* file) {
  std::string log(8192, '\0');
  const int n = sf_command(file, SFC_GET_LOG_INFO, log.data(), static_cast<int>(log.size()));
  log.resize(static_cast<std::size_t>(std::max(n, 0)));
  const std::size_t at = log.find("data : ");
  if (at == std::string::npos) return {0, 0};
  long long announced = 0, available = 0;
  if (std::sscanf(log.c_str() + at, "data : %lld (should be %lld)", &announced, &available) == 2 &&
      announced > available && announced != 0 && announced != 0xFFFFFFFFLL)
    return {announced, available};
  return {0, 0};
}

}  // namespace

AudioInfo probe_audio(const std::filesystem::path& path) {
  SF_INFO info;
  AudioInfo out;
  open_checked(path, info, out);
  return out;
}

namespace {

// Decodes an open, checked file block by block into sink (see read_audio_blocks).
AudioInfo decode_blocks(SNDFILE* file, const SF_INFO& info, AudioInfo out, const std::string& name,
                        const MonoBlockSink& sink, std::size_t block_frames) {
  if (const auto [announced, available] = logged_truncation(file); announced > 0)
    throw IoError(name + ": truncated: the header announces " + std::to_string(announced) + " data bytes, the file holds " +
                  std::to_string(available));
  const auto channels = static_cast<std::size_t>(info.channels);
  std::vector<float> interleaved(block_frames * channels);
  std::vector<float> mono(block_frames);
  const float inv_channels = 1.0f / static_cast<float>(channels);
  const int subtype = info.format & SF_FORMAT_SUBMASK;
  const bool floating = subtype == SF_FORMAT_FLOAT || subtype == SF_FORMAT_DOUBLE;
  std::int64_t decoded = 0;
  for (;;) {
    const sf_count_t got = sf_readf_float(file, interleaved.data(), static_cast<sf_count_t>(block_frames));
    if (got < 0) throw IoError(name + ": decoding failed: " + sf_strerror(file));
    if (got == 0) break;
    const auto n = static_cast<std::size_t>(got);
    if (channels == 1) {
      std::copy_n(interleaved.begin(), n, mono.begin());
    } else if (channels == 2) {
      for (std::size_t i = 0; i < n; ++i) mono[i] = 0.5f * (interleaved[2 * i] + interleaved[2 * i + 1]);
    } else {
      for (std::size_t i = 0; i < n; ++i) {
        float sum = 0.0f;
        for (std::size_t c = 0; c < channels; ++c) sum += interleaved[i * channels + c];
        mono[i] = sum * inv_channels;
      }
    }
    // Only floating-point files can hold NaN or infinity; they would poison every later sum.
    if (floating)
      for (std::size_t i = 0; i < n; ++i)
        if (!std::isfinite(mono[i])) mono[i] = 0.0f;
    decoded += got;
    sink(std::span<const float>(mono.data(), n));
  }
  if (sf_error(file) != SF_ERR_NO_ERROR) throw IoError(name + ": decoding failed: " + sf_strerror(file));
  if (decoded == 0) throw IoError(name + ": no audio frames could be decoded");
  // Compressed formats may announce an estimate; a shortfall of more than 1 % is a damaged file.
  if (static_cast<double>(decoded) < 0.99 * static_cast<double>(out.frames)) {
    throw IoError(name + ": truncated: header announces " + std::to_string(out.frames) + " frames, only " +
                  std::to_string(decoded) + " could be decoded");
  }
  out.frames = decoded;
  out.duration_s = static_cast<double>(decoded) / out.sample_rate_hz;
  return out;
}

sf_count_t view_write(const void*, sf_count_t, void*) { return 0; }

}  // namespace

AudioInfo read_audio_blocks(const std::filesystem::path& path, const MonoBlockSink& sink, std::size_t block_frames) {
  if (block_frames == 0) throw ParameterError("read_audio_blocks: block_frames=0 must be > 0");
  SF_INFO info;
  AudioInfo out;
  SndfilePtr file = open_checked(path, info, out);
  return decode_blocks(file.get(), info, out, path.string(), sink, block_frames);
}

AudioInfo read_audio_memory_blocks(std::span<const std::uint8_t> bytes, const std::string& name,
                                   const MonoBlockSink& sink, std::size_t block_frames) {
  if (block_frames == 0) throw ParameterError("read_audio_memory_blocks: block_frames=0 must be > 0");
  if (bytes.empty()) throw IoError(name + ": no audio frames (empty file)");
  MemoryView view{bytes, 0};
  SF_VIRTUAL_IO io{mem_length<MemoryView>, mem_seek<MemoryView>, mem_read<MemoryView>, view_write, mem_tell<MemoryView>};
  SF_INFO info{};
  SndfilePtr file(sf_open_virtual(&io, SFM_READ, &info, &view));
  if (!file) throw IoError(name + ": cannot open: " + sf_strerror(nullptr));
  AudioInfo out;
  check_info(info, name, out);
  return decode_blocks(file.get(), info, out, name, sink, block_frames);
}

MonoAudio read_audio_mono(const std::filesystem::path& path) {
  MonoAudio audio;
  const AudioInfo info = read_audio_blocks(path, [&](std::span<const float> block) {
    audio.samples.insert(audio.samples.end(), block.begin(), block.end());
  });
  audio.sample_rate_hz = info.sample_rate_hz;
  audio.source_channels = info.channels;
  return audio;
}

namespace {

sf_count_t mem_write(const void* ptr, sf_count_t count, void* user) {
  auto* f = static_cast<MemoryFile*>(user);
  const auto end = static_cast<std::size_t>(f->position + count);
  if (f->bytes.size() < end) f->bytes.resize(end);
  std::memcpy(f->bytes.data() + f->position, ptr, static_cast<std::size_t>(count));
  f->position += count;
  return count;
}

}  // namespace

void write_wav_pcm16(const std::filesystem::path& path, std::span<const float> mono, double sample_rate_hz,
                     int channels) {
  if (!(sample_rate_hz >= kMinSampleRateHz && sample_rate_hz <= kMaxSampleRateHz))
    throw ParameterError("write_wav_pcm16: sample_rate_hz=" + std::to_string(sample_rate_hz) +
                         " must be in [8000, 192000]");
  if (channels < 1 || channels > 64)
    throw ParameterError("write_wav_pcm16: channels=" + std::to_string(channels) + " must be in [1, 64]");
  MemoryFile memory;
  SF_VIRTUAL_IO io{mem_length<MemoryFile>, mem_seek<MemoryFile>, mem_read<MemoryFile>, mem_write, mem_tell<MemoryFile>};
  SF_INFO info{};
  info.samplerate = static_cast<int>(std::lround(sample_rate_hz));
  info.channels = channels;
  info.format = SF_FORMAT_WAV | SF_FORMAT_PCM_16;
  {
    SndfilePtr file(sf_open_virtual(&io, SFM_WRITE, &info, &memory));
    if (!file) throw IoError(path.string() + ": cannot encode WAV: " + sf_strerror(nullptr));
    sf_command(file.get(), SFC_SET_CLIPPING, nullptr, SF_TRUE);
    constexpr std::size_t kBlock = 8192;
    std::vector<float> interleaved(kBlock * static_cast<std::size_t>(channels));
    for (std::size_t start = 0; start < mono.size(); start += kBlock) {
      const std::size_t n = std::min(kBlock, mono.size() - start);
      for (std::size_t i = 0; i < n; ++i)
        for (int c = 0; c < channels; ++c) interleaved[i * static_cast<std::size_t>(channels) + c] = mono[start + i];
      if (sf_writef_float(file.get(), interleaved.data(), static_cast<sf_count_t>(n)) != static_cast<sf_count_t>(n))
        throw IoError(path.string() + ": cannot encode WAV: " + sf_strerror(file.get()));
    }
  }
  write_file_atomically(path, [&](std::ostream& out) {
    out.write(memory.bytes.data(), static_cast<std::streamsize>(memory.bytes.size()));
  });
}

}  // namespace cadence::audio
