#include "audio/stft.h"

#include <cmath>
#include <numbers>
#include <string>

#include <kiss_fftr.h>

#include "core/error.h"

namespace cadence::audio {

struct StftProcessor::Impl {
  StftOptions options;
  FrameSink on_frame;
  kiss_fftr_cfg cfg = nullptr;
  std::vector<float> window;
  std::vector<float> pending;       // samples not yet consumed; pending[0] is at stream position base
  std::size_t read_pos = 0;         // start of the next frame inside pending
  std::vector<float> frame;         // windowed frame (FFT input)
  std::vector<kiss_fft_cpx> spectrum;
  std::vector<float> magnitudes;
  std::size_t frames = 0;
  std::size_t samples_in = 0;
  float scale = 1.0f;
  bool finished = false;

  ~Impl() {
    if (cfg) kiss_fftr_free(cfg);
  }

  void emit_ready(std::size_t limit_frames) {
    const auto n = static_cast<std::size_t>(options.fft_size);
    const auto hop = static_cast<std::size_t>(options.hop_length_samples);
    while (frames < limit_frames && pending.size() - read_pos >= n) {
      const float* src = pending.data() + read_pos;
      for (std::size_t i = 0; i < n; ++i) frame[i] = src[i] * window[i];
      kiss_fftr(cfg, frame.data(), spectrum.data());
      const std::size_t bins = magnitudes.size();
      const kiss_fft_cpx* z = spectrum.data();
      float* out = magnitudes.data();
      for (std::size_t k = 0; k < bins; ++k) out[k] = z[k].r * z[k].r + z[k].i * z[k].i;
      Eigen::Map<Eigen::ArrayXf> mags(out, static_cast<Eigen::Index>(bins));
      mags = scale * mags.sqrt();  // Eigen's vectorized square root
      on_frame(frames, magnitudes);
      ++frames;
      read_pos += hop;
    }
    // Drop consumed samples now and then, so pending stays about one block long.
    if (read_pos > 4 * n && read_pos > pending.size() / 2) {
      pending.erase(pending.begin(), pending.begin() + static_cast<std::ptrdiff_t>(read_pos));
      read_pos = 0;
    }
  }
};

StftProcessor::StftProcessor(const StftOptions& options, FrameSink on_frame) : impl_(std::make_unique<Impl>()) {
  if (options.fft_size < 16 || options.fft_size % 2 != 0)
    throw ParameterError("stft: fft_size=" + std::to_string(options.fft_size) + " must be even and >= 16");
  if (options.hop_length_samples <= 0 || options.hop_length_samples > options.fft_size)
    throw ParameterError("stft: hop_length_samples=" + std::to_string(options.hop_length_samples) +
                         " must be in [1, fft_size]");
  Impl& m = *impl_;
  m.options = options;
  m.on_frame = std::move(on_frame);
  const auto n = static_cast<std::size_t>(options.fft_size);
  m.cfg = kiss_fftr_alloc(options.fft_size, 0, nullptr, nullptr);
  if (!m.cfg) throw ParameterError("stft: KissFFT cannot plan fft_size=" + std::to_string(options.fft_size));
  m.window.resize(n);
  double sum = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    // Periodic Hann: sums to a constant under 50 % overlap.
    const double s = std::sin(std::numbers::pi * static_cast<double>(i) / static_cast<double>(n));
    m.window[i] = static_cast<float>(s * s);
    sum += s * s;
  }
  m.scale = static_cast<float>(2.0 / sum);
  m.frame.resize(n);
  m.spectrum.resize(n / 2 + 1);
  m.magnitudes.resize(n / 2 + 1);
  // Frame 0 is centred on sample 0: half a window of zeros precedes the signal.
  m.pending.assign(n / 2, 0.0f);
}

StftProcessor::~StftProcessor() = default;

void StftProcessor::push(std::span<const float> samples) {
  Impl& m = *impl_;
  m.pending.insert(m.pending.end(), samples.begin(), samples.end());
  m.samples_in += samples.size();
  m.emit_ready(static_cast<std::size_t>(-1));
}

void StftProcessor::finish() {
  Impl& m = *impl_;
  if (m.finished) return;
  m.finished = true;
  if (m.samples_in == 0) return;
  const auto hop = static_cast<std::size_t>(m.options.hop_length_samples);
  const std::size_t total_frames = m.samples_in / hop + 1;
  m.pending.insert(m.pending.end(), static_cast<std::size_t>(m.options.fft_size), 0.0f);
  m.emit_ready(total_frames);
}

std::size_t StftProcessor::frames_emitted() const { return impl_->frames; }
int StftProcessor::bin_count() const { return impl_->options.fft_size / 2 + 1; }

Eigen::MatrixXf stft_magnitudes(std::span<const float> samples, const StftOptions& options) {
  std::vector<std::vector<float>> rows;
  StftProcessor stft(options, [&](std::size_t, std::span<const float> mags) { rows.emplace_back(mags.begin(), mags.end()); });
  stft.push(samples);
  stft.finish();
  Eigen::MatrixXf out(static_cast<Eigen::Index>(rows.size()), stft.bin_count());
  for (std::size_t r = 0; r < rows.size(); ++r)
    for (std::size_t k = 0; k < rows[r].size(); ++k) out(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(k)) = rows[r][k];
  return out;
}

}  // namespace cadence::audio
