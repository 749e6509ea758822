#include "audio/structure.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "audio/audio_file.h"
#include "audio/stft.h"
#include "core/error.h"
#include "core/units.h"

namespace cadence::audio {
namespace {

constexpr int kPitchClasses = 12;
constexpr double kDbFloor = -100.0;

void require(bool ok, const std::string& message) {
  if (!ok) throw ParameterError("structure: " + message);
}

std::string num(double x) {
  std::string s = std::to_string(x);
  s.erase(s.find_last_not_of('0') + 1);
  if (!s.empty() && s.back() == '.') s.pop_back();
  return s;
}

bool in_range(double x, double lo, double hi) { return x >= lo && x <= hi; }

int nearest_power_of_two(double n) { return 1 << std::max(4, static_cast<int>(std::lround(std::log2(n)))); }

double hz_to_mel(double hz) { return 2595.0 * std::log10(1.0 + hz / 700.0); }
double mel_to_hz(double mel) { return 700.0 * (std::pow(10.0, mel / 2595.0) - 1.0); }

// Triangular band b spans mel points b .. b + 2 with its peak at b + 1 (HTK layout).
struct MelBand {
  int first_bin = 0;
  std::vector<float> weights;  // for bins first_bin, first_bin + 1, ...
};

std::vector<MelBand> mel_filterbank(const StructureOptions& o, double rate_hz, int fft_size) {
  const double max_hz = std::min(o.mel_max_hz, 0.5 * rate_hz);
  const double lo = hz_to_mel(o.mel_min_hz);
  const double hi = hz_to_mel(max_hz);
  const double bin_hz = rate_hz / fft_size;
  const int bins = fft_size / 2 + 1;
  std::vector<MelBand> bands(static_cast<std::size_t>(o.mel_bands));
  for (int b = 0; b < o.mel_bands; ++b) {
    const double step = (hi - lo) / (o.mel_bands + 1);
    const double f0 = mel_to_hz(lo + step * b), f1 = mel_to_hz(lo + step * (b + 1)), f2 = mel_to_hz(lo + step * (b + 2));
    MelBand& band = bands[static_cast<std::size_t>(b)];
    const int k0 = std::max(0, static_cast<int>(std::ceil(f0 / bin_hz)));
    const int k2 = std::min(bins - 1, static_cast<int>(std::floor(f2 / bin_hz)));
    band.first_bin = k0;
    for (int k = k0; k <= k2; ++k) {
      const double f = k * bin_hz;
      const double w = f <= f1 ? (f - f0) / (f1 - f0) : (f2 - f) / (f2 - f1);
      band.weights.push_back(static_cast<float>(std::max(0.0, w)));
    }
    // A band narrower than one bin takes the bin nearest its peak, so no band is always empty.
    if (band.weights.empty() || *std::max_element(band.weights.begin(), band.weights.end()) <= 0.0f) {
      band.first_bin = std::clamp(static_cast<int>(std::lround(f1 / bin_hz)), 0, bins - 1);
      band.weights.assign(1, 1.0f);
    }
  }
  return bands;
}

// Rows of m scaled to unit length; rows of (near) zero length become zero.
void normalize_rows(Eigen::MatrixXd& m) {
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    const double n = m.row(r).norm();
    if (n > 1e-12) m.row(r) /= n;
    else m.row(r).setZero();
  }
}

// Cosine similarity of unit rows, z-scored over the matrix; false when the group carries no contrast.
bool zscored_cosine(const Eigen::MatrixXd& unit_rows, Eigen::MatrixXd& out) {
  out = unit_rows * unit_rows.transpose();
  const double mean = out.mean();
  const double var = (out.array() - mean).square().mean();
  if (!(var > 1e-12)) return false;
  out = (out.array() - mean) / std::sqrt(var);
  return true;
}

// Gaussian taper of the checkerboard kernel: offset from the kernel centre in beats, half width L.
double taper(double offset, int half_width) {
  const double sigma = 0.5 * half_width;
  return std::exp(-0.5 * (offset / sigma) * (offset / sigma));
}

// Mean of similarity over rows [r0, r1) x columns [c0, c1), the main diagonal left out.
double block_mean(const Eigen::MatrixXd& s, std::size_t r0, std::size_t r1, std::size_t c0, std::size_t c1) {
  double sum = 0.0;
  std::size_t n = 0;
  for (std::size_t r = r0; r < r1; ++r)
    for (std::size_t c = c0; c < c1; ++c)
      if (r != c) {
        sum += s(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c));
        ++n;
      }
  return n ? sum / static_cast<double>(n) : 0.0;
}

std::size_t nearest_index(const std::vector<double>& sorted, double t) {
  const auto it = std::lower_bound(sorted.begin(), sorted.end(), t);
  if (it == sorted.begin()) return 0;
  if (it == sorted.end()) return sorted.size() - 1;
  const auto i = static_cast<std::size_t>(it - sorted.begin());
  return (sorted[i] - t < t - sorted[i - 1]) ? i : i - 1;
}

// Sections from sorted boundary beat indices, then labels (step 6).
MusicStructure build_sections(const Eigen::MatrixXd& s, const MusicAnalysis& analysis, std::vector<std::size_t> starts,
                              const StructureOptions& o) {
  MusicStructure out;
  const std::size_t beats = analysis.beat_times_s.size();
  std::sort(starts.begin(), starts.end());
  starts.insert(starts.begin(), 0);
  for (std::size_t k = 0; k < starts.size(); ++k) {
    Section sec;
    sec.first_beat = starts[k];
    const std::size_t end_beat = k + 1 < starts.size() ? starts[k + 1] : beats;
    sec.beat_count = end_beat - sec.first_beat;
    sec.start_s = k == 0 ? 0.0 : analysis.beat_times_s[sec.first_beat];
    sec.end_s = k + 1 < starts.size() ? analysis.beat_times_s[end_beat] : std::max(analysis.duration_s, analysis.beat_times_s.back());
    if (k > 0) out.boundary_times_s.push_back(sec.start_s);
    out.sections.push_back(sec);
  }
  std::vector<double> within(out.sections.size());
  for (std::size_t i = 0; i < out.sections.size(); ++i) {
    const Section& a = out.sections[i];
    within[i] = block_mean(s, a.first_beat, a.first_beat + a.beat_count, a.first_beat, a.first_beat + a.beat_count);
  }
  int next_label = 0;
  for (std::size_t j = 0; j < out.sections.size(); ++j) {
    Section& b = out.sections[j];
    double best_margin = -1.0;
    for (std::size_t i = 0; i < j; ++i) {
      const Section& a = out.sections[i];
      const double cross = block_mean(s, a.first_beat, a.first_beat + a.beat_count, b.first_beat, b.first_beat + b.beat_count);
      const double margin = cross - (0.5 * (within[i] + within[j]) - o.repeat_tolerance);
      if (margin >= 0.0 && margin > best_margin) {
        best_margin = margin;
        b.label = a.label;
        b.repeat_of = a.repeat_of >= 0 ? a.repeat_of : static_cast<int>(i);
      }
    }
    if (best_margin < 0.0) b.label = next_label++;
  }
  return out;
}

MusicStructure single_section(const MusicAnalysis& analysis) {
  MusicStructure out;
  Section sec;
  sec.end_s = analysis.duration_s;
  sec.beat_count = analysis.beat_times_s.size();
  out.sections.push_back(sec);
  return out;
}

}  // namespace

void validate_structure_options(const StructureOptions& o) {
  require(in_range(o.window_s, 0.02, 0.75), "window_s=" + num(o.window_s) + " must be in [0.02, 0.75]");
  require(in_range(o.frames_per_s, 2.0, 200.0), "frames_per_s=" + num(o.frames_per_s) + " must be in [2, 200]");
  require(o.chroma_min_hz > 0.0 && o.chroma_min_hz < o.chroma_max_hz,
          "chroma_min_hz=" + num(o.chroma_min_hz) + " and chroma_max_hz=" + num(o.chroma_max_hz) + " need 0 < min < max");
  require(o.mel_bands >= 4 && o.mel_bands <= 128, "mel_bands=" + std::to_string(o.mel_bands) + " must be in [4, 128]");
  require(o.mel_min_hz > 0.0 && o.mel_min_hz < o.mel_max_hz,
          "mel_min_hz=" + num(o.mel_min_hz) + " and mel_max_hz=" + num(o.mel_max_hz) + " need 0 < min < max");
  require(o.timbre_coefficients >= 1 && o.timbre_coefficients <= o.mel_bands,
          "timbre_coefficients=" + std::to_string(o.timbre_coefficients) + " must be in [1, mel_bands]");
  require(in_range(o.rhythm_window_s, 1.0, 20.0), "rhythm_window_s=" + num(o.rhythm_window_s) + " must be in [1, 20]");
  require(o.rhythm_min_lag_s > 0.0 && o.rhythm_min_lag_s < o.rhythm_max_lag_s && o.rhythm_max_lag_s <= 0.5 * o.rhythm_window_s,
          "rhythm_min_lag_s=" + num(o.rhythm_min_lag_s) + " and rhythm_max_lag_s=" + num(o.rhythm_max_lag_s) +
              " need 0 < min < max <= rhythm_window_s / 2");
  require(o.rhythm_lags_per_octave >= 2 && o.rhythm_lags_per_octave <= 48,
          "rhythm_lags_per_octave=" + std::to_string(o.rhythm_lags_per_octave) + " must be in [2, 48]");
  require(o.chroma_weight >= 0.0 && o.timbre_weight >= 0.0 && o.rhythm_weight >= 0.0 &&
              o.chroma_weight + o.timbre_weight + o.rhythm_weight > 0.0,
          "chroma_weight, timbre_weight and rhythm_weight must be >= 0 and not all 0");
  require(in_range(o.kernel_bars, 0.5, 32.0), "kernel_bars=" + num(o.kernel_bars) + " must be in [0.5, 32]");
  require(in_range(o.min_section_bars, 0.5, 64.0), "min_section_bars=" + num(o.min_section_bars) + " must be in [0.5, 64]");
  require(o.min_novelty >= 0.0, "min_novelty=" + num(o.min_novelty) + " must be >= 0");
  require(o.repeat_tolerance >= 0.0, "repeat_tolerance=" + num(o.repeat_tolerance) + " must be >= 0");
  require(o.default_beats_per_bar >= 1 && o.default_beats_per_bar <= 16,
          "default_beats_per_bar=" + std::to_string(o.default_beats_per_bar) + " must be in [1, 16]");
}

struct StructureFeatureProcessor::Impl {
  StructureOptions options;
  double frames_per_s = 0.0;
  std::vector<int> pitch_class;  // per FFT bin: 0..11, or -1 outside the chroma range
  std::vector<MelBand> mel;
  std::vector<float> chroma_rows;  // frames x 12, row-major
  std::vector<float> mel_rows;     // frames x mel_bands, row-major
  std::unique_ptr<StftProcessor> stft;

  void on_frame(std::span<const float> mags) {
    float chroma[kPitchClasses] = {};
    for (std::size_t k = 0; k < mags.size(); ++k)
      if (pitch_class[k] >= 0) chroma[pitch_class[k]] += mags[k] * mags[k];
    chroma_rows.insert(chroma_rows.end(), chroma, chroma + kPitchClasses);
    for (const MelBand& band : mel) {
      double e = 0.0;
      for (std::size_t i = 0; i < band.weights.size(); ++i) {
        const float m = mags[static_cast<std::size_t>(band.first_bin) + i];
        e += band.weights[i] * m * m;
      }
      mel_rows.push_back(static_cast<float>(std::max(kDbFloor, 10.0 * std::log10(std::max(e, 1e-30)))));
    }
  }
};

StructureFeatureProcessor::StructureFeatureProcessor(double sample_rate_hz, const StructureOptions& options)
    : impl_(std::make_unique<Impl>()) {
  validate_structure_options(options);
  require(in_range(sample_rate_hz, kMinSampleRateHz, kMaxSampleRateHz),
          "sample_rate_hz=" + num(sample_rate_hz) + " must be in [8000, 192000]");
  Impl& m = *impl_;
  m.options = options;
  StftOptions stft;
  stft.fft_size = nearest_power_of_two(seconds_to_samples(options.window_s, sample_rate_hz));
  stft.hop_length_samples = static_cast<int>(std::lround(sample_rate_hz / options.frames_per_s));
  require(stft.hop_length_samples >= 1 && stft.hop_length_samples <= stft.fft_size,
          "frames_per_s=" + num(options.frames_per_s) + " gives a hop longer than the window");
  m.frames_per_s = sample_rate_hz / stft.hop_length_samples;
  const int bins = stft.fft_size / 2 + 1;
  m.pitch_class.assign(static_cast<std::size_t>(bins), -1);
  for (int k = 1; k < bins; ++k) {
    const double hz = k * sample_rate_hz / stft.fft_size;
    if (hz < options.chroma_min_hz || hz > options.chroma_max_hz) continue;
    // MIDI pitch 69 is A4 = 440 Hz; pitch class 0 is C.
    const long pitch = std::lround(69.0 + 12.0 * std::log2(hz / 440.0));
    m.pitch_class[static_cast<std::size_t>(k)] = static_cast<int>(((pitch % kPitchClasses) + kPitchClasses) % kPitchClasses);
  }
  m.mel = mel_filterbank(options, sample_rate_hz, stft.fft_size);
  m.stft = std::make_unique<StftProcessor>(stft, [&m](std::size_t, std::span<const float> mags) { m.on_frame(mags); });
}

StructureFeatureProcessor::~StructureFeatureProcessor() = default;

void StructureFeatureProcessor::push(std::span<const float> mono) { impl_->stft->push(mono); }

StructureFrames StructureFeatureProcessor::finish() {
  Impl& m = *impl_;
  m.stft->finish();
  StructureFrames out;
  out.frames_per_s = m.frames_per_s;
  const auto frames = static_cast<Eigen::Index>(m.chroma_rows.size() / kPitchClasses);
  const auto bands = static_cast<Eigen::Index>(m.mel.size());
  out.chroma = Eigen::Map<const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
      m.chroma_rows.data(), frames, kPitchClasses);
  out.log_mel = Eigen::Map<const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
      m.mel_rows.data(), frames, bands);
  return out;
}

BeatFeatures beat_sync_features(const StructureFrames& frames, const OnsetEnvelope& envelope,
                                const std::vector<double>& beat_times_s, double duration_s,
                                const StructureOptions& o) {
  validate_structure_options(o);
  BeatFeatures out;
  out.beat_times_s = beat_times_s;
  const auto beats = static_cast<Eigen::Index>(beat_times_s.size());
  const Eigen::Index frame_count = frames.chroma.rows();
  const Eigen::Index bands = frames.log_mel.cols();
  Eigen::MatrixXd chroma = Eigen::MatrixXd::Zero(beats, kPitchClasses);
  Eigen::MatrixXd log_mel = Eigen::MatrixXd::Zero(beats, bands);
  for (Eigen::Index i = 0; i < beats && frame_count > 0; ++i) {
    const double start = beat_times_s[static_cast<std::size_t>(i)];
    double end = i + 1 < beats ? beat_times_s[static_cast<std::size_t>(i + 1)] : duration_s;
    if (i + 1 == beats && i > 0) end = std::min(end, start + (start - beat_times_s[static_cast<std::size_t>(i - 1)]));
    auto f0 = static_cast<Eigen::Index>(std::ceil(start * frames.frames_per_s));
    auto f1 = static_cast<Eigen::Index>(std::ceil(end * frames.frames_per_s));
    f0 = std::clamp<Eigen::Index>(f0, 0, frame_count - 1);
    f1 = std::clamp<Eigen::Index>(f1, f0 + 1, frame_count);  // an interval shorter than a frame takes one frame
    chroma.row(i) = frames.chroma.middleRows(f0, f1 - f0).cast<double>().colwise().mean();
    log_mel.row(i) = frames.log_mel.middleRows(f0, f1 - f0).cast<double>().colwise().mean();
  }

  // Chroma: log compression relative to the song's strongest pitch class, then unit rows.
  const double peak = chroma.size() ? chroma.maxCoeff() : 0.0;
  out.chroma = peak > 0.0 ? Eigen::MatrixXd((1.0 + 100.0 * chroma.array() / peak).log()) : chroma;
  normalize_rows(out.chroma);

  // Timbre: DCT-II of the log-mel bands, each coefficient z-scored over the song.
  const int coeffs = std::min<int>(o.timbre_coefficients, static_cast<int>(bands));
  Eigen::MatrixXd dct(bands, coeffs);
  for (Eigen::Index m = 0; m < bands; ++m)
    for (int n = 0; n < coeffs; ++n)
      dct(m, n) = std::cos(std::numbers::pi * n * (static_cast<double>(m) + 0.5) / static_cast<double>(bands));
  out.timbre = log_mel * dct;
  for (Eigen::Index c = 0; c < out.timbre.cols() && beats > 0; ++c) {
    const double mean = out.timbre.col(c).mean();
    const double sd = std::sqrt((out.timbre.col(c).array() - mean).square().mean());
    out.timbre.col(c) = sd > 1e-9 ? Eigen::VectorXd((out.timbre.col(c).array() - mean) / sd) : Eigen::VectorXd::Zero(beats);
  }

  // Rhythm: windowed autocorrelation of the onset envelope at log-spaced lags.
  const int lag_count = 1 + static_cast<int>(std::floor(o.rhythm_lags_per_octave * std::log2(o.rhythm_max_lag_s / o.rhythm_min_lag_s)));
  out.rhythm = Eigen::MatrixXd::Zero(beats, lag_count);
  const auto& env = envelope.values;
  if (!env.empty() && envelope.frames_per_s > 0.0) {
    const double fps = envelope.frames_per_s;
    const auto half = static_cast<long>(std::lround(0.5 * o.rhythm_window_s * fps));
    std::vector<double> x(static_cast<std::size_t>(2 * half + 1));
    for (Eigen::Index i = 0; i < beats; ++i) {
      const double start = beat_times_s[static_cast<std::size_t>(i)];
      const double end = i + 1 < beats ? beat_times_s[static_cast<std::size_t>(i + 1)] : std::min(duration_s, start + 0.5);
      const long centre = std::lround(0.5 * (start + end) * fps);
      double mean = 0.0;
      for (long t = -half; t <= half; ++t) {
        const long f = centre + t;
        x[static_cast<std::size_t>(t + half)] = (f >= 0 && f < static_cast<long>(env.size())) ? env[static_cast<std::size_t>(f)] : 0.0;
        mean += x[static_cast<std::size_t>(t + half)];
      }
      mean /= static_cast<double>(x.size());
      for (long t = -half; t <= half; ++t) {
        const double w = 0.5 * (1.0 + std::cos(std::numbers::pi * static_cast<double>(t) / static_cast<double>(half + 1)));
        x[static_cast<std::size_t>(t + half)] = w * (x[static_cast<std::size_t>(t + half)] - mean);
      }
      for (int j = 0; j < lag_count; ++j) {
        const double lag = o.rhythm_min_lag_s * std::exp2(static_cast<double>(j) / o.rhythm_lags_per_octave) * fps;
        const auto whole = static_cast<std::size_t>(lag);
        const double frac = lag - static_cast<double>(whole);
        double r = 0.0;
        for (std::size_t t = 0; t + whole + 1 < x.size(); ++t)
          r += x[t] * ((1.0 - frac) * x[t + whole] + frac * x[t + whole + 1]);
        out.rhythm(i, j) = r;
      }
      out.rhythm.row(i).array() -= out.rhythm.row(i).mean();
    }
    normalize_rows(out.rhythm);
  }
  return out;
}

Eigen::MatrixXd self_similarity(const BeatFeatures& features, const StructureOptions& o) {
  validate_structure_options(o);
  const auto beats = static_cast<Eigen::Index>(features.beat_times_s.size());
  Eigen::MatrixXd sum = Eigen::MatrixXd::Zero(beats, beats);
  double weight = 0.0;
  Eigen::MatrixXd group;
  Eigen::MatrixXd timbre = features.timbre;
  normalize_rows(timbre);
  const std::pair<const Eigen::MatrixXd*, double> groups[] = {
      {&features.chroma, o.chroma_weight}, {&timbre, o.timbre_weight}, {&features.rhythm, o.rhythm_weight}};
  for (const auto& [rows, w] : groups) {
    if (w <= 0.0 || rows->rows() != beats || rows->cols() == 0) continue;
    if (!zscored_cosine(*rows, group)) continue;
    sum += w * group;
    weight += w;
  }
  if (weight <= 0.0) return sum;
  // The weighted mean is z-scored again, so thresholds are in standard deviations of this matrix.
  Eigen::MatrixXd out;
  const double mean = sum.mean() / weight;
  const double var = (sum.array() / weight - mean).square().mean();
  if (!(var > 1e-12)) return Eigen::MatrixXd::Zero(beats, beats);
  out = (sum.array() / weight - mean) / std::sqrt(var);
  return out;
}

std::vector<double> checkerboard_novelty(const Eigen::MatrixXd& s, int half_width_beats) {
  if (half_width_beats < 1) throw ParameterError("structure: half_width_beats=" + std::to_string(half_width_beats) + " must be >= 1");
  if (s.rows() != s.cols()) throw ParameterError("structure: the similarity matrix must be square");
  const auto n = static_cast<long>(s.rows());
  const long l = half_width_beats;
  std::vector<double> out(static_cast<std::size_t>(n), 0.0);
  for (long i = 1; i < n; ++i) {
    // Beats i - l .. i - 1 precede the boundary at beat i, beats i .. i + l - 1 follow it.
    const long lo = std::max(0L, i - l), hi = std::min(n, i + l);
    double within = 0.0, within_w = 0.0, cross = 0.0, cross_w = 0.0;
    for (long r = lo; r < hi; ++r) {
      const double gr = taper(static_cast<double>(r - i) + 0.5, half_width_beats);
      for (long c = lo; c < hi; ++c) {
        if (r == c) continue;
        const double w = gr * taper(static_cast<double>(c - i) + 0.5, half_width_beats);
        const double v = s(r, c);
        if ((r < i) == (c < i)) {
          within += w * v;
          within_w += w;
        } else {
          cross += w * v;
          cross_w += w;
        }
      }
    }
    if (within_w > 0.0 && cross_w > 0.0) out[static_cast<std::size_t>(i)] = within / within_w - cross / cross_w;
  }
  return out;
}

MusicStructure segment_structure(const Eigen::MatrixXd& s, const MusicAnalysis& analysis, const StructureOptions& o) {
  validate_structure_options(o);
  const std::vector<double>& beat_times = analysis.beat_times_s;
  const std::size_t beats = beat_times.size();
  if (static_cast<std::size_t>(s.rows()) != beats || s.rows() != s.cols())
    throw ParameterError("structure: the similarity matrix is " + std::to_string(s.rows()) + " x " + std::to_string(s.cols()) +
                         ", expected one row and column per beat (" + std::to_string(beats) + ")");
  if (beats < 2) return single_section(analysis);
  const int beats_per_bar = analysis.beats_per_bar > 0 ? analysis.beats_per_bar : o.default_beats_per_bar;
  const int half_width = std::max(1, static_cast<int>(std::lround(o.kernel_bars * beats_per_bar)));
  const auto min_beats = static_cast<std::size_t>(std::max(1L, std::lround(o.min_section_bars * beats_per_bar)));
  const std::vector<double> novelty = checkerboard_novelty(s, half_width);

  // Candidate peaks, strongest first.
  std::vector<std::size_t> candidates;
  for (std::size_t i = 1; i < beats; ++i) {
    if (novelty[i] < o.min_novelty) continue;
    const std::size_t lo = i >= min_beats ? i - min_beats : 0, hi = std::min(beats - 1, i + min_beats);
    if (*std::max_element(novelty.begin() + static_cast<std::ptrdiff_t>(lo), novelty.begin() + static_cast<std::ptrdiff_t>(hi) + 1) <= novelty[i])
      candidates.push_back(i);
  }
  std::stable_sort(candidates.begin(), candidates.end(), [&](std::size_t a, std::size_t b) { return novelty[a] > novelty[b]; });

  std::vector<std::size_t> starts;
  for (std::size_t i : candidates) {
    std::size_t at = i;
    if (!analysis.downbeat_times_s.empty()) {
      const double bar_start = analysis.downbeat_times_s[nearest_index(analysis.downbeat_times_s, beat_times[i])];
      at = nearest_index(beat_times, bar_start);
    }
    if (at < min_beats || beats - at < min_beats) continue;
    const bool apart = std::all_of(starts.begin(), starts.end(), [&](std::size_t b) { return (at > b ? at - b : b - at) >= min_beats; });
    if (apart) starts.push_back(at);
  }
  // A boundary between two sections of the same label is not a change of material: drop it and label
  // the merged sections again, until neighbours differ.
  MusicStructure out = build_sections(s, analysis, starts, o);
  for (bool merged = true; merged;) {
    merged = false;
    std::vector<std::size_t> kept;
    for (std::size_t k = 1; k < out.sections.size(); ++k) {
      if (out.sections[k].label == out.sections[k - 1].label) merged = true;
      else kept.push_back(out.sections[k].first_beat);
    }
    if (merged) out = build_sections(s, analysis, kept, o);
  }
  out.novelty = novelty;
  out.novelty_times_s = beat_times;
  return out;
}

namespace {

MusicStructure structure_from_frames(const StructureFrames& frames, const MusicAnalysis& analysis, const StructureOptions& o) {
  if (analysis.beat_times_s.size() < 2) return single_section(analysis);
  const BeatFeatures features = beat_sync_features(frames, analysis.envelope, analysis.beat_times_s, analysis.duration_s, o);
  return segment_structure(self_similarity(features, o), analysis, o);
}

}  // namespace

MusicStructure analyze_structure(std::span<const float> mono, double sample_rate_hz, const MusicAnalysis& analysis,
                                 const StructureOptions& o) {
  StructureFeatureProcessor processor(sample_rate_hz, o);
  processor.push(mono);
  return structure_from_frames(processor.finish(), analysis, o);
}

MusicStructure analyze_structure_file(const std::filesystem::path& path, const MusicAnalysis& analysis,
                                      const StructureOptions& o) {
  const AudioInfo probe = probe_audio(path);
  StructureFeatureProcessor processor(probe.sample_rate_hz, o);
  read_audio_blocks(path, [&](std::span<const float> block) { processor.push(block); });
  return structure_from_frames(processor.finish(), analysis, o);
}

}  // namespace cadence::audio
