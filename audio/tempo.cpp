#include "audio/tempo.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <sstream>
#include <string>

#include <kiss_fftr.h>

#include "core/error.h"
#include "core/numerics.h"
#include "core/units.h"

namespace cadence::audio {
namespace {

void check(bool ok, const char* name, double value, const char* rule) {
  if (!ok) {
    std::ostringstream msg;
    msg << "tempo: " << name << "=" << value << " " << rule;
    throw ParameterError(msg.str());
  }
}

void validate(const TempoOptions& o) {
  check(o.min_bpm > 0.0 && std::isfinite(o.min_bpm), "min_bpm", o.min_bpm, "must be > 0");
  check(o.max_bpm > o.min_bpm && o.max_bpm <= 400.0, "max_bpm", o.max_bpm, "must be in (min_bpm, 400]");
  check(o.tempo_hint_bpm == 0.0 || (o.tempo_hint_bpm >= o.min_bpm && o.tempo_hint_bpm <= o.max_bpm), "tempo_hint_bpm",
        o.tempo_hint_bpm, "must be 0 (none) or in [min_bpm, max_bpm]");
  check(o.prior_center_bpm > 0.0, "prior_center_bpm", o.prior_center_bpm, "must be > 0");
  check(o.prior_width_octaves > 0.0, "prior_width_octaves", o.prior_width_octaves, "must be > 0");
  check(o.hint_width_octaves > 0.0, "hint_width_octaves", o.hint_width_octaves, "must be > 0");
  check(o.window_s >= 2.0 && o.window_s <= 60.0, "window_s", o.window_s, "must be in [2, 60]");
  check(o.hop_s > 0.0 && o.hop_s <= o.window_s, "hop_s", o.hop_s, "must be in (0, window_s]");
  check(o.change_penalty >= 0.0, "change_penalty", o.change_penalty, "must be >= 0");
}

// Autocorrelation of windowed segments by FFT (Wiener-Khinchin), reusing one plan.
class Autocorrelator {
public:
  explicit Autocorrelator(std::size_t length) : n_(fft_size_for(2 * length)) {
    forward_ = kiss_fftr_alloc(static_cast<int>(n_), 0, nullptr, nullptr);
    inverse_ = kiss_fftr_alloc(static_cast<int>(n_), 1, nullptr, nullptr);
    buffer_.resize(n_);
    spectrum_.resize(n_ / 2 + 1);
  }
  ~Autocorrelator() {
    kiss_fftr_free(forward_);
    kiss_fftr_free(inverse_);
  }
  Autocorrelator(const Autocorrelator&) = delete;
  Autocorrelator& operator=(const Autocorrelator&) = delete;

  // out[l] = sum_i x[i] x[i + l] for l < max_lag.
  void run(const std::vector<float>& x, std::size_t max_lag, std::vector<double>& out) {
    std::fill(buffer_.begin(), buffer_.end(), 0.0f);
    std::copy(x.begin(), x.end(), buffer_.begin());
    kiss_fftr(forward_, buffer_.data(), spectrum_.data());
    for (auto& c : spectrum_) {
      c.r = c.r * c.r + c.i * c.i;
      c.i = 0.0f;
    }
    kiss_fftri(inverse_, spectrum_.data(), buffer_.data());
    out.resize(max_lag);
    const double scale = 1.0 / static_cast<double>(n_);
    for (std::size_t l = 0; l < max_lag; ++l) out[l] = buffer_[l] * scale;
  }

private:
  static std::size_t fft_size_for(std::size_t n) {
    std::size_t size = 64;
    while (size < n) size *= 2;
    return size;
  }
  std::size_t n_;
  kiss_fftr_cfg forward_ = nullptr;
  kiss_fftr_cfg inverse_ = nullptr;
  std::vector<float> buffer_;
  std::vector<kiss_fft_cpx> spectrum_;
};

double interpolate(const std::vector<double>& a, double lag) {
  const auto i = static_cast<std::size_t>(lag);
  if (i + 1 >= a.size()) return a.empty() ? 0.0 : a.back();
  const double f = lag - static_cast<double>(i);
  return a[i] * (1.0 - f) + a[i + 1] * f;
}

constexpr int kCombMultiples = 6;  // the largest multiple the comb reads (triple meter: 6 tau)
constexpr double kGridStep = 1.01;  // BPM grid ratio: 1 % steps, below the 4 % tempo tolerance

struct Grid {
  std::vector<double> bpm;
  std::vector<double> lag_frames;  // [frames/s] * [60 s/min] / [beats/min] = [frames/beat]
};

Grid make_grid(const TempoOptions& o, double frames_per_s) {
  Grid g;
  for (double b = o.min_bpm; b <= o.max_bpm * 1.0000001; b *= kGridStep) {
    g.bpm.push_back(b);
    g.lag_frames.push_back(frames_per_s * kSecondsPerMinute / b);
  }
  return g;
}

// Comb salience of every grid lag from a normalized autocorrelation a (a[0] = 1). A beat period tau is
// supported by its own periodicity and by the grouping of beats into bars: duple (2 tau, 4 tau) or triple
// (3 tau, 6 tau), whichever is stronger (Davies & Plumbley 2007 sum the first four multiples; grouping
// them by meter is our departure: a dotted period 3/2 tau then no longer inherits the bar periodicity of
// the true beat, which resolves the 2:3 ambiguity). Each tooth averages a over k tau +- (k - 1) frames,
// widening with k as in Davies & Plumbley. Multiples beyond the valid lags are left out.
void comb_salience(const std::vector<double>& a, const Grid& g, double max_valid_lag, std::vector<double>& out) {
  out.assign(g.bpm.size(), 0.0);
  auto tooth = [&](double tau, int k) {
    const int width = std::min(k, 4) - 1;
    double sum = 0.0;
    for (int v = -width; v <= width; ++v) sum += interpolate(a, k * tau + v);
    return sum / (2 * width + 1);
  };
  auto group = [&](double tau, int k1, int k2) {
    double sum = 0.0;
    int used = 0;
    for (int k : {k1, k2}) {
      if (k * tau + 4 > max_valid_lag) break;
      sum += tooth(tau, k);
      ++used;
    }
    return used > 0 ? sum / used : -1.0;
  };
  for (std::size_t j = 0; j < g.bpm.size(); ++j) {
    const double tau = g.lag_frames[j];
    if (tau + 1 > max_valid_lag) continue;
    const double own = tooth(tau, 1);
    const double bars = std::max(group(tau, 2, 4), group(tau, 3, 6));
    out[j] = std::max(0.0, bars < 0.0 ? own : 0.5 * (own + bars));
  }
}

double log_normal_prior(double bpm, double centre_bpm, double width_octaves) {
  const double z = std::log2(bpm / centre_bpm) / width_octaves;
  return std::exp(-0.5 * z * z);
}

std::size_t nearest_grid(const Grid& g, double bpm) {
  std::size_t best = 0;
  for (std::size_t j = 1; j < g.bpm.size(); ++j)
    if (std::abs(std::log(g.bpm[j] / bpm)) < std::abs(std::log(g.bpm[best] / bpm))) best = j;
  return best;
}

// Best grid point within +-3 % of bpm (a metrical relative of a peak need not fall on the grid).
std::size_t local_peak(const Grid& g, const std::vector<double>& score, double bpm) {
  std::size_t best = nearest_grid(g, bpm);
  for (std::size_t j = 0; j < g.bpm.size(); ++j)
    if (std::abs(std::log(g.bpm[j] / bpm)) < 0.03 && score[j] > score[best]) best = j;
  return best;
}

}  // namespace

double TempoEstimate::bpm_at(double time_s) const {
  if (curve_bpm.empty()) return tempo_bpm;
  if (time_s <= curve_times_s.front()) return curve_bpm.front();
  if (time_s >= curve_times_s.back()) return curve_bpm.back();
  const auto it = std::upper_bound(curve_times_s.begin(), curve_times_s.end(), time_s);
  const std::size_t i = static_cast<std::size_t>(it - curve_times_s.begin());
  const double t0 = curve_times_s[i - 1], t1 = curve_times_s[i];
  const double f = (time_s - t0) / (t1 - t0);
  // Interpolate in log tempo, the scale tempo changes are judged on.
  return std::exp(std::log(curve_bpm[i - 1]) * (1.0 - f) + std::log(curve_bpm[i]) * f);
}

namespace {

// Comb salience over the grid for each window of window_s seconds (hop hop_s; a shorter file is one
// window), and the window centres in s.
struct WindowSaliences {
  std::vector<std::vector<double>> salience;  // per window, per grid point
  std::vector<double> centres_s;
};

WindowSaliences window_saliences(const std::vector<double>& values, double fps, const Grid& grid,
                                 const TempoOptions& options) {
  WindowSaliences out;
  const std::size_t n = values.size();
  const std::size_t win = std::min(n, static_cast<std::size_t>(std::lround(options.window_s * fps)));
  const std::size_t hop = std::max<std::size_t>(1, static_cast<std::size_t>(std::lround(options.hop_s * fps)));
  const double max_lag_needed = grid.lag_frames.front() * kCombMultiples + kCombMultiples + 2;
  // Lags up to 3/4 of the window: beyond that the overlap is too short to estimate anything.
  const double max_valid_lag = 0.75 * static_cast<double>(win);
  const std::size_t max_lag = static_cast<std::size_t>(std::min(max_lag_needed, max_valid_lag)) + 2;

  // Autocorrelation of the window itself, to undo the taper's bias at long lags.
  std::vector<float> taper(win);
  for (std::size_t i = 0; i < win; ++i)
    taper[i] = static_cast<float>(0.5 - 0.5 * std::cos(2.0 * std::numbers::pi * (i + 0.5) / static_cast<double>(win)));
  Autocorrelator acf(win);
  std::vector<double> taper_acf;
  acf.run(taper, max_lag, taper_acf);

  std::vector<float> segment(win);
  std::vector<double> a;
  for (std::size_t start = 0;; start += hop) {
    const std::size_t s = std::min(start, n - win);
    double mean = 0.0;
    for (std::size_t i = 0; i < win; ++i) mean += values[s + i];
    mean /= static_cast<double>(win);
    for (std::size_t i = 0; i < win; ++i) segment[i] = static_cast<float>((values[s + i] - mean) * taper[i]);
    acf.run(segment, max_lag, a);
    std::vector<double> sal;
    if (a[0] > 1e-12) {
      for (std::size_t l = 0; l < a.size(); ++l) a[l] = a[l] / (a[0] * std::max(taper_acf[l] / taper_acf[0], 1e-3));
      comb_salience(a, grid, max_valid_lag, sal);
    } else {
      sal.assign(grid.bpm.size(), 0.0);
    }
    out.salience.push_back(std::move(sal));
    out.centres_s.push_back((static_cast<double>(s) + 0.5 * static_cast<double>(win)) / fps);
    if (s + win >= n) break;
  }
  return out;
}

// The global tempo from the mean salience over windows (the tempo that covers most of the music wins),
// weighted by the prior; fills result.candidates and result.tempo_bpm (0 without periodicity).
void choose_global_tempo(const WindowSaliences& windows, const Grid& grid, const TempoOptions& options,
                         TempoEstimate& result) {
  std::vector<double> global(grid.bpm.size(), 0.0);
  for (const auto& sal : windows.salience)
    for (std::size_t j = 0; j < sal.size(); ++j) global[j] += sal[j] / static_cast<double>(windows.salience.size());
  const double peak = *std::max_element(global.begin(), global.end());
  if (!(peak > 1e-6)) return;
  const bool hinted = options.tempo_hint_bpm > 0.0;
  const double centre = hinted ? options.tempo_hint_bpm : options.prior_center_bpm;
  const double width = hinted ? options.hint_width_octaves : options.prior_width_octaves;
  std::vector<double> weighted(grid.bpm.size());
  for (std::size_t j = 0; j < grid.bpm.size(); ++j)
    weighted[j] = global[j] / peak * log_normal_prior(grid.bpm[j], centre, width);
  const std::size_t best =
      static_cast<std::size_t>(std::max_element(weighted.begin(), weighted.end()) - weighted.begin());

  // Explicit metrical alternatives: double/half and 2:3 relatives of the best lag, each at its own peak.
  const double ratios[] = {1.0, 2.0, 0.5, 1.5, 2.0 / 3.0};
  std::size_t chosen = best;
  for (double r : ratios) {
    const double bpm = grid.bpm[best] * r;
    if (bpm < options.min_bpm || bpm > options.max_bpm) continue;
    const std::size_t j = local_peak(grid, weighted, bpm);
    result.candidates.push_back({grid.bpm[j], global[j] / peak, weighted[j]});
    if (weighted[j] > weighted[chosen]) chosen = j;
  }
  std::stable_sort(result.candidates.begin(), result.candidates.end(),
                   [](const TempoCandidate& x, const TempoCandidate& y) { return x.weighted > y.weighted; });
  // Parabolic refinement of the chosen peak on the log-BPM grid. chosen is the best grid point within
  // +-3 %, so at least as high as its neighbours: a peak or a plateau.
  double tempo = grid.bpm[chosen];
  if (chosen > 0 && chosen + 1 < grid.bpm.size())
    tempo *= std::pow(kGridStep, parabolic_peak_offset(weighted[chosen - 1], weighted[chosen], weighted[chosen + 1]));
  result.tempo_bpm = tempo;
}

// Local tempo curve: Viterbi over the grid within half an octave of the global tempo (the metrical level
// is decided globally; the local tempo may drift or jump within it). One BPM per window.
std::vector<double> tempo_curve(const WindowSaliences& windows, const Grid& grid, double tempo,
                                const TempoOptions& options) {
  std::vector<std::size_t> band;
  for (std::size_t j = 0; j < grid.bpm.size(); ++j)
    if (std::abs(std::log2(grid.bpm[j] / tempo)) <= 0.5) band.push_back(j);
  const std::size_t count = windows.salience.size();
  const std::size_t m = band.size();
  std::vector<double> score(m), next(m);
  // State w * m + k: window w at band tempo k; one predecessor per state for core's backtrack().
  std::vector<int> predecessor(count * m, -1);
  std::vector<double> change_cost(m * m);
  for (std::size_t k = 0; k < m; ++k)
    for (std::size_t q = 0; q < m; ++q)
      change_cost[k * m + q] = options.change_penalty * std::abs(std::log2(grid.bpm[band[k]] / grid.bpm[band[q]]));
  std::vector<double> band_prior(m);
  for (std::size_t k = 0; k < m; ++k) band_prior[k] = log_normal_prior(grid.bpm[band[k]], tempo, 0.5);
  std::vector<double> local(m);
  auto local_scores = [&](std::size_t w) {
    const auto& sal = windows.salience[w];
    const double mx = *std::max_element(sal.begin(), sal.end());
    for (std::size_t k = 0; k < m; ++k) local[k] = (mx > 1e-9 ? sal[band[k]] / mx : 0.0) * band_prior[k];
  };
  local_scores(0);
  score = local;
  for (std::size_t w = 1; w < count; ++w) {
    local_scores(w);
    for (std::size_t k = 0; k < m; ++k) {
      double best_prev = -std::numeric_limits<double>::infinity();
      std::size_t arg = k;
      const double* cost = change_cost.data() + k * m;
      for (std::size_t q = 0; q < m; ++q) {
        if (score[q] - cost[q] > best_prev) {
          best_prev = score[q] - cost[q];
          arg = q;
        }
      }
      next[k] = best_prev + local[k];
      predecessor[w * m + k] = static_cast<int>((w - 1) * m + arg);
    }
    std::swap(score, next);
  }
  const auto k = static_cast<int>(std::max_element(score.begin(), score.end()) - score.begin());
  std::vector<double> curve;
  for (const int state : backtrack(predecessor, static_cast<int>((count - 1) * m) + k))
    curve.push_back(grid.bpm[band[static_cast<std::size_t>(state) % m]]);
  return curve;
}

}  // namespace

TempoEstimate estimate_tempo(const OnsetEnvelope& envelope, const TempoOptions& options) {
  validate(options);
  validate_envelope(envelope);
  TempoEstimate result;
  const Grid grid = make_grid(options, envelope.frames_per_s);
  if (envelope.values.size() < 8 || grid.bpm.size() < 2) return result;
  const WindowSaliences windows = window_saliences(envelope.values, envelope.frames_per_s, grid, options);
  choose_global_tempo(windows, grid, options, result);
  if (!(result.tempo_bpm > 0.0)) return result;
  result.curve_times_s = windows.centres_s;
  result.curve_bpm = tempo_curve(windows, grid, result.tempo_bpm, options);
  return result;
}

double tempo_from_beats(const std::vector<double>& beat_times_s, int window_beats) {
  const std::size_t n = beat_times_s.size();
  if (n < 2) return 0.0;
  const std::size_t w = std::clamp<std::size_t>(static_cast<std::size_t>(std::max(window_beats, 2)), 2, n);
  // Slope of the least-squares line t = a + period * index over beats [s, s + w).
  auto slope = [&](std::size_t s) {
    double mi = 0.0, mt = 0.0;
    for (std::size_t i = 0; i < w; ++i) {
      mi += static_cast<double>(i);
      mt += beat_times_s[s + i];
    }
    mi /= static_cast<double>(w);
    mt /= static_cast<double>(w);
    double num = 0.0, den = 0.0;
    for (std::size_t i = 0; i < w; ++i) {
      num += (static_cast<double>(i) - mi) * (beat_times_s[s + i] - mt);
      den += (static_cast<double>(i) - mi) * (static_cast<double>(i) - mi);
    }
    return num / den;
  };
  // Each inter-beat interval gets the local period of the window centred on it, weighted by its length.
  std::vector<std::pair<double, double>> periods;  // (period s, weight s)
  for (std::size_t j = 0; j + 1 < n; ++j) {
    const std::size_t s = std::min(j - std::min(j, (w - 1) / 2), n - w);
    periods.emplace_back(slope(s), beat_times_s[j + 1] - beat_times_s[j]);
  }
  std::sort(periods.begin(), periods.end());
  double total = 0.0;
  for (const auto& p : periods) total += p.second;
  double acc = 0.0;
  for (const auto& p : periods) {
    acc += p.second;
    if (acc >= 0.5 * total) return p.first > 0.0 ? period_s_to_bpm(p.first) : 0.0;
  }
  return 0.0;
}

}  // namespace cadence::audio
