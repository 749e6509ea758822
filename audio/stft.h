// Short-time Fourier transform magnitudes with KissFFT's real FFT (kiss_fftr), Hann window.
//
// Framing convention: frame i is centred on sample i * hop_length_samples (the signal is treated as
// zero before its start and after its end), so frame i sits at time i * hop / sample_rate. A signal of
// n samples gives floor(n / hop) + 1 frames (1 frame for n < hop, 0 frames for n == 0).
// Magnitudes are scaled so that a full-scale sine at a bin centre has magnitude 1 (divided by sum(w)/2).
#pragma once

#include <cstddef>
#include <functional>
#include <memory>
#include <span>
#include <vector>

#include <Eigen/Core>

namespace cadence::audio {

struct StftOptions {
  int fft_size = 1024;            // window length = FFT length in samples; even, >= 16
  int hop_length_samples = 220;   // > 0, <= fft_size
};

// Streaming STFT: push() mono blocks of any size; on_frame(frame_index, magnitudes) is called for every
// completed frame (magnitudes has fft_size / 2 + 1 bins); finish() flushes the last frames (zero padded).
// Throws ParameterError for bad options. Scratch memory is owned by the object (no allocation per frame).
class StftProcessor {
public:
  using FrameSink = std::function<void(std::size_t frame_index, std::span<const float> magnitudes)>;
  StftProcessor(const StftOptions& options, FrameSink on_frame);
  ~StftProcessor();
  StftProcessor(const StftProcessor&) = delete;
  StftProcessor& operator=(const StftProcessor&) = delete;

  void push(std::span<const float> samples);
  void finish();
  std::size_t frames_emitted() const;
  int bin_count() const;

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Whole-signal convenience: frames x (fft_size / 2 + 1) magnitudes.
Eigen::MatrixXf stft_magnitudes(std::span<const float> samples, const StftOptions& options = {});

}  // namespace cadence::audio
