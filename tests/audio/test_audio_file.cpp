#include <cmath>
#include <fstream>
#include <vector>

#include <catch2/catch.hpp>
#include <sndfile.h>

#include "audio/audio_file.h"
#include "core/error.h"
#include "test_support.h"

using cadence::audio::probe_audio;
using cadence::audio::read_audio_blocks;
using cadence::audio::read_audio_mono;
using cadence::audio::write_wav_pcm16;

namespace {

std::vector<float> sine(double freq_hz, double rate_hz, std::size_t n, double amp = 0.5) {
  std::vector<float> x(n);
  for (std::size_t i = 0; i < n; ++i) x[i] = static_cast<float>(amp * std::sin(2.0 * M_PI * freq_hz * static_cast<double>(i) / rate_hz));
  return x;
}

// Writes interleaved samples with libsndfile in any format (the library under test only reads).
bool write_with_sndfile(const std::filesystem::path& path, int format, int rate, int channels, const std::vector<float>& interleaved) {
  SF_INFO info{};
  info.samplerate = rate;
  info.channels = channels;
  info.format = format;
  if (!sf_format_check(&info)) return false;
  SNDFILE* f = sf_open(path.string().c_str(), SFM_WRITE, &info);
  if (!f) return false;
  sf_writef_float(f, interleaved.data(), static_cast<sf_count_t>(interleaved.size() / static_cast<std::size_t>(channels)));
  sf_close(f);
  return true;
}

}  // namespace

TEST_CASE("16-bit WAV round trip keeps samples within quantization", "[audio][audio_file]") {
  cadence::test::TempDir dir;
  const auto x = sine(440.0, 22050.0, 22050);
  write_wav_pcm16(dir / "a.wav", x, 22050.0);
  const auto info = probe_audio(dir / "a.wav");
  CHECK(info.sample_rate_hz == 22050.0);
  CHECK(info.channels == 1);
  CHECK(info.frames == 22050);
  CHECK(info.duration_s == Approx(1.0));
  const auto audio = read_audio_mono(dir / "a.wav");
  REQUIRE(audio.samples.size() == x.size());
  double max_err = 0.0;
  for (std::size_t i = 0; i < x.size(); ++i) max_err = std::max(max_err, std::abs(static_cast<double>(audio.samples[i] - x[i])));
  CHECK(max_err < 1.0 / 32768.0 + 1e-6);
}

TEST_CASE("stereo is mixed to the mean of the channels", "[audio][audio_file]") {
  cadence::test::TempDir dir;
  std::vector<float> interleaved;
  for (int i = 0; i < 1000; ++i) {
    interleaved.push_back(0.5f);
    interleaved.push_back(-0.25f);
  }
  REQUIRE(write_with_sndfile(dir / "s.wav", SF_FORMAT_WAV | SF_FORMAT_FLOAT, 44100, 2, interleaved));
  const auto audio = read_audio_mono(dir / "s.wav");
  CHECK(audio.source_channels == 2);
  REQUIRE(audio.samples.size() == 1000);
  CHECK(audio.samples[10] == Approx(0.125f));
}

TEST_CASE("blocks are consecutive and bounded", "[audio][audio_file]") {
  cadence::test::TempDir dir;
  write_wav_pcm16(dir / "b.wav", sine(100.0, 8000.0, 10000), 8000.0, 3);
  std::size_t total = 0, largest = 0;
  const auto info = read_audio_blocks(dir / "b.wav", [&](std::span<const float> b) {
    total += b.size();
    largest = std::max(largest, b.size());
  }, 1024);
  CHECK(total == 10000);
  CHECK(largest == 1024);
  CHECK(info.channels == 3);
}

TEST_CASE("PCM 8/24/32-bit, float, FLAC, Ogg Vorbis, Opus and MP3 decode to the same signal", "[audio][audio_file]") {
  cadence::test::TempDir dir;
  const auto x = sine(440.0, 48000.0, 48000, 0.4);
  const std::pair<const char*, int> formats[] = {
      {"u8.wav", SF_FORMAT_WAV | SF_FORMAT_PCM_U8}, {"p24.wav", SF_FORMAT_WAV | SF_FORMAT_PCM_24},
      {"p32.wav", SF_FORMAT_WAV | SF_FORMAT_PCM_32}, {"f.wav", SF_FORMAT_WAV | SF_FORMAT_FLOAT},
      {"a.flac", SF_FORMAT_FLAC | SF_FORMAT_PCM_16}, {"a.ogg", SF_FORMAT_OGG | SF_FORMAT_VORBIS},
      {"a.opus", SF_FORMAT_OGG | SF_FORMAT_OPUS}, {"a.mp3", SF_FORMAT_MPEG | SF_FORMAT_MPEG_LAYER_III}};
  for (const auto& [name, format] : formats) {
    INFO(name);
    if (!write_with_sndfile(dir / name, format, 48000, 1, x)) {
      WARN(std::string("libsndfile cannot write ") + name + "; skipped");
      continue;
    }
    const auto audio = read_audio_mono(dir / name);
    CHECK(audio.sample_rate_hz == 48000.0);
    REQUIRE(audio.samples.size() >= 47000);
    double energy = 0.0;
    for (float v : audio.samples) energy += static_cast<double>(v) * v;
    // RMS of a 0.4 sine is 0.283; lossy and 8-bit codecs stay close.
    CHECK(std::sqrt(energy / static_cast<double>(audio.samples.size())) == Approx(0.4 / std::sqrt(2.0)).epsilon(0.05));
  }
}

TEST_CASE("sample rates from 8 to 192 kHz are accepted", "[audio][audio_file]") {
  cadence::test::TempDir dir;
  for (double rate : {8000.0, 192000.0}) {
    write_wav_pcm16(dir / "r.wav", sine(200.0, rate, 1000), rate);
    CHECK(probe_audio(dir / "r.wav").sample_rate_hz == rate);
  }
}

TEST_CASE("a missing file is an IoError naming it", "[audio][audio_file]") {
  REQUIRE_THROWS_AS(probe_audio("/nonexistent/song.wav"), cadence::IoError);
  REQUIRE_THROWS_WITH(read_audio_mono("/nonexistent/song.wav"), Catch::Contains("/nonexistent/song.wav: cannot open"));
}

TEST_CASE("an empty file is an IoError", "[audio][audio_file]") {
  cadence::test::TempDir dir;
  std::ofstream(dir / "empty.wav").close();
  REQUIRE_THROWS_WITH(read_audio_mono(dir / "empty.wav"), Catch::Contains("empty.wav: no audio frames"));
}

TEST_CASE("a WAV header without samples is an IoError", "[audio][audio_file]") {
  cadence::test::TempDir dir;
  write_wav_pcm16(dir / "zero.wav", std::vector<float>{}, 22050.0);
  REQUIRE_THROWS_WITH(read_audio_mono(dir / "zero.wav"), Catch::Contains("zero.wav: no audio frames"));
}

TEST_CASE("an unsupported file is an IoError naming the reason", "[audio][audio_file]") {
  cadence::test::TempDir dir;
  std::ofstream(dir / "text.wav") << "this is not audio at all, just some text that is long enough\n";
  REQUIRE_THROWS_WITH(read_audio_mono(dir / "text.wav"), Catch::Contains("text.wav: cannot open:"));
}

TEST_CASE("a truncated WAV is an IoError", "[audio][audio_file]") {
  cadence::test::TempDir dir;
  write_wav_pcm16(dir / "t.wav", sine(440.0, 22050.0, 22050), 22050.0);
  const auto size = std::filesystem::file_size(dir / "t.wav");
  std::filesystem::resize_file(dir / "t.wav", size / 2);
  REQUIRE_THROWS_WITH(read_audio_mono(dir / "t.wav"), Catch::Contains("t.wav: truncated"));
}

TEST_CASE("a sample rate outside 8-192 kHz is an IoError", "[audio][audio_file]") {
  cadence::test::TempDir dir;
  std::vector<float> x(4000, 0.1f);
  REQUIRE(write_with_sndfile(dir / "low.wav", SF_FORMAT_WAV | SF_FORMAT_PCM_16, 4000, 1, x));
  REQUIRE_THROWS_WITH(probe_audio(dir / "low.wav"), Catch::Contains("low.wav: sample rate 4000 Hz is outside"));
}

TEST_CASE("write_wav_pcm16 rejects bad parameters", "[audio][audio_file]") {
  cadence::test::TempDir dir;
  const std::vector<float> x(10, 0.0f);
  REQUIRE_THROWS_WITH(write_wav_pcm16(dir / "x.wav", x, 1000.0), Catch::Contains("sample_rate_hz"));
  REQUIRE_THROWS_WITH(write_wav_pcm16(dir / "x.wav", x, 22050.0, 0), Catch::Contains("channels=0"));
  REQUIRE_THROWS_AS(read_audio_blocks(dir / "x.wav", [](std::span<const float>) {}, 0), cadence::ParameterError);
}
