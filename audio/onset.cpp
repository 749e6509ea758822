#include "audio/onset.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>
#include <string>

#include <Eigen/Core>

#include "audio/audio_file.h"
#include "audio/stft.h"
#include "core/error.h"

namespace cadence::audio {
namespace {

void check_range(const char* name, double value, double lo, double hi) {
  if (!(value >= lo && value <= hi)) {
    std::ostringstream msg;
    msg << "onset: " << name << "=" << value << " must be in [" << lo << ", " << hi << "]";
    throw ParameterError(msg.str());
  }
}

void validate_options(const OnsetOptions& o, double sample_rate_hz) {
  check_range("sample_rate_hz", sample_rate_hz, kMinSampleRateHz, kMaxSampleRateHz);
  check_range("frames_per_s", o.frames_per_s, 50.0, 400.0);
  check_range("window_s", o.window_s, 0.01, 0.2);
  check_range("min_hz", o.min_hz, 1.0, 20000.0);
  check_range("max_hz", o.max_hz, o.min_hz * 1.5, 96000.0);
  check_range("bands_per_octave", o.bands_per_octave, 1, 48);
  check_range("log_gain", o.log_gain, 1e-6, 1e12);
  if (o.max_filter_bands < 1 || o.max_filter_bands % 2 == 0)
    throw ParameterError("onset: max_filter_bands=" + std::to_string(o.max_filter_bands) + " must be odd and >= 1");
  check_range("diff_frames", o.diff_frames, 1, 16);
  check_range("low_band_max_hz", o.low_band_max_hz, 0.0, 20000.0);
}

// Integer-factor decimation with a Hann-windowed sinc low-pass of 2 K D + 1 taps, cut off at the output
// Nyquist frequency. Linear phase with a delay of exactly K output samples, which is compensated, so the
// output sample j sits at input sample j D. The kernel is symmetric and zero at every multiple of D
// (except 0), so only the K (D - 1) non-zero tap pairs are evaluated.
class Decimator {
public:
  explicit Decimator(int factor) : factor_(static_cast<std::size_t>(factor)) {
    half_ = kHalfTaps * factor_;
    double sum = 0.0;
    std::vector<double> h(half_ + 1);
    for (std::size_t k = 0; k <= half_; ++k) {
      const double x = static_cast<double>(k) / static_cast<double>(factor_);
      const double sinc = k == 0 ? 1.0 : std::sin(std::numbers::pi * x) / (std::numbers::pi * x);
      const double w = 0.5 + 0.5 * std::cos(std::numbers::pi * static_cast<double>(k) / static_cast<double>(half_ + 1));
      h[k] = sinc * w;
      sum += k == 0 ? h[k] : 2.0 * h[k];
    }
    centre_tap_ = static_cast<float>(h[0] / sum);
    for (std::size_t k = 1; k <= half_; ++k)
      if (k % factor_ != 0) {
        offsets_.push_back(k);
        taps_.push_back(static_cast<float>(h[k] / sum));
      }
    buffer_.assign(half_, 0.0f);  // x[-half .. -1] = 0
  }

  template <class Sink>
  void push(std::span<const float> in, Sink&& sink) {
    buffer_.insert(buffer_.end(), in.begin(), in.end());
    inputs_ += in.size();
    run(sink, static_cast<std::size_t>(-1));
  }

  template <class Sink>
  void finish(Sink&& sink) {
    const std::size_t outputs = (inputs_ + factor_ - 1) / factor_;
    buffer_.insert(buffer_.end(), 2 * half_ + 1, 0.0f);
    run(sink, outputs);
  }

private:
  // Polyphase evaluation: the buffer is split into its D phases (x[m D + r]), so every tap becomes a
  // contiguous, vectorizable multiply-add over all pending outputs. With half = K D and a tap at
  // k = q D + r (0 < r < D), output j reads phase r at j + K + q and phase D - r at j + K - q - 1.
  template <class Sink>
  void run(Sink& sink, std::size_t max_outputs) {
    const std::size_t available = buffer_.size() > start_ + 2 * half_ ? (buffer_.size() - start_ - 2 * half_ - 1) / factor_ + 1 : 0;
    const std::size_t count = std::min(available, max_outputs - produced_);
    if (count == 0) return;
    const std::size_t phase_len = count + 2 * kHalfTaps + 1;
    phases_.resize(factor_);
    for (std::size_t r = 0; r < factor_; ++r) {
      phases_[r].assign(phase_len, 0.0f);
      for (std::size_t m = 0; m < phase_len; ++m) {
        const std::size_t i = start_ + m * factor_ + r;
        if (i < buffer_.size()) phases_[r][m] = buffer_[i];
      }
    }
    out_.assign(count, 0.0f);
    float* y = out_.data();
    {
      const float* p0 = phases_[0].data() + kHalfTaps;
      for (std::size_t j = 0; j < count; ++j) y[j] = centre_tap_ * p0[j];
    }
    for (std::size_t i = 0; i < taps_.size(); ++i) {
      const std::size_t k = offsets_[i], q = k / factor_, r = k % factor_;
      const float* ahead = phases_[r].data() + kHalfTaps + q;
      const float* behind = phases_[factor_ - r].data() + kHalfTaps - q - 1;
      const float h = taps_[i];
      for (std::size_t j = 0; j < count; ++j) y[j] += h * (ahead[j] + behind[j]);
    }
    start_ += count * factor_;
    produced_ += count;
    sink(std::span<const float>(out_.data(), out_.size()));
    if (start_ > 65536) {
      buffer_.erase(buffer_.begin(), buffer_.begin() + static_cast<std::ptrdiff_t>(start_));
      start_ = 0;
    }
  }

  static constexpr std::size_t kHalfTaps = 8;
  std::size_t factor_;
  std::size_t half_ = 0;
  float centre_tap_ = 1.0f;
  std::vector<std::size_t> offsets_;
  std::vector<float> taps_;
  std::vector<float> buffer_;
  std::vector<float> out_;
  std::vector<std::vector<float>> phases_;
  std::size_t start_ = 0;     // buffer index of the first input sample of the next output's window
  std::size_t inputs_ = 0;
  std::size_t produced_ = 0;
};

constexpr double kMaxAnalysisRateHz = 32000.0;

// 8-bit quantization of the tonal band levels: 40 steps per decade (0.5 dB), up to 6.4 decades.
constexpr double kTonalScale = 40.0;
constexpr double kTonalMinHz = 60.0;
constexpr double kTonalMaxHz = 2000.0;
// Upper edge of the mid band and lower edge of the high band of OnsetEnvelope::mid_values / high_values.
constexpr double kHighBandMinHz = 2000.0;

struct Band {
  int first_bin = 0;
  double centre_hz = 0.0;
  std::vector<float> weights;  // triangular, area-normalized
  bool low = false;
  bool high = false;
};

std::vector<Band> make_filterbank(const OnsetOptions& o, double rate_hz, int fft_size) {
  const double bin_hz = rate_hz / fft_size;
  const int bins = fft_size / 2 + 1;
  const double max_hz = std::min(o.max_hz, 0.45 * rate_hz);
  // Centre frequencies on a grid of bands_per_octave per octave, referenced to A4 = 440 Hz, mapped to
  // the nearest FFT bin; duplicates merged.
  std::vector<int> centres;
  const double step = 1.0 / o.bands_per_octave;
  for (double e = std::floor(std::log2(o.min_hz / 440.0) / step) * step; ; e += step) {
    const double f = 440.0 * std::exp2(e);
    if (f > max_hz) break;
    if (f < o.min_hz) continue;
    const int bin = std::clamp(static_cast<int>(std::lround(f / bin_hz)), 1, bins - 2);
    if (centres.empty() || bin > centres.back()) centres.push_back(bin);
  }
  std::vector<Band> bands;
  for (std::size_t j = 1; j + 1 < centres.size(); ++j) {
    const int lo = centres[j - 1], mid = centres[j], hi = centres[j + 1];
    Band band;
    band.first_bin = lo;
    double area = 0.0;
    for (int k = lo; k <= hi; ++k) {
      double w = k <= mid ? static_cast<double>(k - lo) / (mid - lo) : static_cast<double>(hi - k) / (hi - mid);
      band.weights.push_back(static_cast<float>(w));
      area += w;
    }
    for (float& w : band.weights) w = static_cast<float>(w / area);
    band.low = mid * bin_hz <= o.low_band_max_hz;
    band.high = mid * bin_hz > kHighBandMinHz;
    band.centre_hz = mid * bin_hz;
    bands.push_back(std::move(band));
  }
  return bands;
}

int round_pow2(double n) { return 1 << std::max(4, static_cast<int>(std::lround(std::log2(n)))); }

}  // namespace

void validate_envelope(const OnsetEnvelope& envelope) {
  if (!(envelope.frames_per_s > 0.0) || !std::isfinite(envelope.frames_per_s))
    throw ParameterError("onset envelope: frames_per_s=" + std::to_string(envelope.frames_per_s) + " must be > 0");
  for (std::size_t i = 0; i < envelope.values.size(); ++i)
    if (!(envelope.values[i] >= 0.0) || !std::isfinite(envelope.values[i]))
      throw ParameterError("onset envelope: values[" + std::to_string(i) + "]=" + std::to_string(envelope.values[i]) +
                           " must be finite and >= 0");
  if (!envelope.tonal_levels.empty() &&
      (envelope.tonal_band_count <= 0 ||
       envelope.tonal_levels.size() != envelope.values.size() * static_cast<std::size_t>(envelope.tonal_band_count)))
    throw ParameterError("onset envelope: tonal_levels has " + std::to_string(envelope.tonal_levels.size()) +
                         " values, expected frames x tonal_band_count = " + std::to_string(envelope.values.size()) + " x " +
                         std::to_string(envelope.tonal_band_count));
  const auto check_length = [&](const std::vector<double>& band, const char* name) {
    if (!band.empty() && band.size() != envelope.values.size())
      throw ParameterError(std::string("onset envelope: ") + name + " has " + std::to_string(band.size()) +
                           " frames, values has " + std::to_string(envelope.values.size()));
  };
  check_length(envelope.low_values, "low_values");
  check_length(envelope.mid_values, "mid_values");
  check_length(envelope.high_values, "high_values");
}

double envelope_peak_near(const std::vector<double>& v, double frames_per_s, double t_s, long reach) {
  const long c = std::lround(t_s * frames_per_s);
  double mx = 0.0;
  for (long j = std::max(0L, c - reach); j <= c + reach && j < static_cast<long>(v.size()); ++j) mx = std::max(mx, v[static_cast<std::size_t>(j)]);
  return mx;
}

struct OnsetProcessor::Impl {
  OnsetOptions options;
  int decimation = 1;
  double rate_hz = 0.0;
  int fft_size = 0;
  int hop = 0;
  std::unique_ptr<Decimator> decimator;
  std::unique_ptr<StftProcessor> stft;
  std::vector<Band> bands;
  std::vector<std::vector<float>> history;  // last diff_frames log-band frames, ring, max-filtered
  std::vector<float> current;
  std::vector<double> flux;
  std::vector<double> low_flux;
  std::vector<double> mid_flux;
  std::vector<double> high_flux;
  std::size_t tonal_first = 0, tonal_count = 0;  // bands [tonal_first, tonal_first + tonal_count)
  std::vector<std::uint8_t> tonal;
  bool finished = false;

  void on_frame(std::size_t index, std::span<const float> mags) {
    const std::size_t nb = bands.size();
    for (std::size_t b = 0; b < nb; ++b) {
      const Band& band = bands[b];
      float sum = 0.0f;
      const float* m = mags.data() + band.first_bin;
      for (std::size_t k = 0; k < band.weights.size(); ++k) sum += band.weights[k] * m[k];
      current[b] = sum;
    }
    // log10(1 + gain * m), with Eigen's vectorized logarithm.
    Eigen::Map<Eigen::ArrayXf> bands_log(current.data(), static_cast<Eigen::Index>(nb));
    bands_log = (1.0f + static_cast<float>(options.log_gain) * bands_log).log() * static_cast<float>(1.0 / std::numbers::ln10);
    const auto lag = static_cast<std::size_t>(options.diff_frames);
    std::vector<float>& reference = history[index % lag];  // holds frame index - lag (zeros at start)
    double total = 0.0, low = 0.0, high = 0.0;
    for (std::size_t b = 0; b < nb; ++b) {
      const double d = static_cast<double>(current[b]) - reference[b];
      if (d > 0.0) {
        total += d;
        if (bands[b].low) low += d;
        if (bands[b].high) high += d;
      }
    }
    flux.push_back(total);
    low_flux.push_back(low);
    mid_flux.push_back(total - low - high);
    high_flux.push_back(high);
    for (std::size_t b = tonal_first; b < tonal_first + tonal_count; ++b)
      tonal.push_back(static_cast<std::uint8_t>(std::clamp(std::lround(kTonalScale * current[b]), 0L, 255L)));
    // Store the maximum-filtered current frame as the reference for frame index + lag.
    const int half = options.max_filter_bands / 2;
    for (std::size_t b = 0; b < nb; ++b) {
      float mx = current[b];
      for (int o = -half; o <= half; ++o) {
        const long j = static_cast<long>(b) + o;
        if (j >= 0 && j < static_cast<long>(nb)) mx = std::max(mx, current[static_cast<std::size_t>(j)]);
      }
      reference[b] = mx;
    }
  }
};

OnsetProcessor::OnsetProcessor(double sample_rate_hz, const OnsetOptions& options) : impl_(std::make_unique<Impl>()) {
  validate_options(options, sample_rate_hz);
  Impl& m = *impl_;
  m.options = options;
  m.decimation = sample_rate_hz > kMaxAnalysisRateHz ? static_cast<int>(std::ceil(sample_rate_hz / kMaxAnalysisRateHz)) : 1;
  m.rate_hz = sample_rate_hz / m.decimation;
  m.fft_size = round_pow2(options.window_s * m.rate_hz);
  m.hop = std::max(1, static_cast<int>(std::lround(m.rate_hz / options.frames_per_s)));
  m.bands = make_filterbank(options, m.rate_hz, m.fft_size);
  if (m.bands.empty()) throw ParameterError("onset: no filterbank band between min_hz and max_hz at this sample rate");
  m.current.assign(m.bands.size(), 0.0f);
  for (std::size_t b = 0; b < m.bands.size(); ++b) {
    if (m.bands[b].centre_hz < kTonalMinHz) m.tonal_first = b + 1;
    if (m.bands[b].centre_hz <= kTonalMaxHz) m.tonal_count = b + 1 - m.tonal_first;
  }
  m.history.assign(static_cast<std::size_t>(options.diff_frames), std::vector<float>(m.bands.size(), 0.0f));
  if (m.decimation > 1) m.decimator = std::make_unique<Decimator>(m.decimation);
  m.stft = std::make_unique<StftProcessor>(StftOptions{m.fft_size, m.hop},
                                           [&m](std::size_t i, std::span<const float> mags) { m.on_frame(i, mags); });
}

OnsetProcessor::~OnsetProcessor() = default;

void OnsetProcessor::push(std::span<const float> mono) {
  Impl& m = *impl_;
  if (m.decimator)
    m.decimator->push(mono, [&m](std::span<const float> out) { m.stft->push(out); });
  else
    m.stft->push(mono);
}

OnsetEnvelope OnsetProcessor::finish() {
  Impl& m = *impl_;
  OnsetEnvelope env;
  env.frames_per_s = m.rate_hz / m.hop;
  if (m.finished) return env;
  m.finished = true;
  if (m.decimator) m.decimator->finish([&m](std::span<const float> out) { m.stft->push(out); });
  m.stft->finish();
  const auto normalize = [](std::vector<double>& v) {
    if (v.empty()) return 0.0;
    double mean = 0.0;
    for (double x : v) mean += x;
    mean /= static_cast<double>(v.size());
    double var = 0.0;
    for (double x : v) var += (x - mean) * (x - mean);
    const double sd = std::sqrt(var / static_cast<double>(v.size()));
    if (sd > 1e-9)
      for (double& x : v) x /= sd;
    else
      std::fill(v.begin(), v.end(), 0.0);
    return sd;
  };
  env.flux_scale = normalize(m.flux);
  normalize(m.low_flux);
  normalize(m.mid_flux);
  normalize(m.high_flux);
  env.values = std::move(m.flux);
  env.low_values = std::move(m.low_flux);
  env.mid_values = std::move(m.mid_flux);
  env.high_values = std::move(m.high_flux);
  env.tonal_band_count = static_cast<int>(m.tonal_count);
  env.tonal_levels = std::move(m.tonal);
  if (env.tonal_band_count == 0) env.tonal_levels.clear();
  return env;
}

double OnsetProcessor::analysis_rate_hz() const { return impl_->rate_hz; }
int OnsetProcessor::fft_size() const { return impl_->fft_size; }
int OnsetProcessor::hop_length_samples() const { return impl_->hop; }

OnsetEnvelope onset_strength(std::span<const float> mono, double sample_rate_hz, const OnsetOptions& options) {
  OnsetProcessor processor(sample_rate_hz, options);
  processor.push(mono);
  return processor.finish();
}

}  // namespace cadence::audio
