// Synthetic test music with beats known by construction: click trains, a drum pattern, tempo changes.
// Deterministic (fixed seeds). Samples are mono floats at full scale 1.
#pragma once

#include <cmath>
#include <numbers>
#include <random>
#include <vector>

namespace cadence::test {

// Beat times of a piecewise-constant tempo: tempo_bpm[i] holds from change_s[i - 1] (0 for i = 0).
inline std::vector<double> beat_grid(double start_s, double end_s, const std::vector<double>& tempo_bpm,
                                     const std::vector<double>& change_s = {}) {
  std::vector<double> beats;
  std::size_t segment = 0;
  for (double t = start_s; t < end_s;) {
    beats.push_back(t);
    while (segment < change_s.size() && t >= change_s[segment] - 1e-9) ++segment;
    t += 60.0 / tempo_bpm[std::min(segment, tempo_bpm.size() - 1)];
  }
  return beats;
}

// A click: a 1.5 kHz sine burst with a 5 ms exponential decay (amplitude amp), added at time t_s.
inline void add_click(std::vector<float>& out, double rate_hz, double t_s, double amp = 0.5, double freq_hz = 1500.0) {
  const auto start = static_cast<long>(std::lround(t_s * rate_hz));
  const long len = static_cast<long>(0.04 * rate_hz);
  for (long i = 0; i < len && start + i < static_cast<long>(out.size()); ++i) {
    if (start + i < 0) continue;
    const double t = static_cast<double>(i) / rate_hz;
    out[static_cast<std::size_t>(start + i)] += static_cast<float>(amp * std::exp(-t / 0.005) * std::sin(2.0 * std::numbers::pi * freq_hz * t));
  }
}

inline std::vector<float> click_track(const std::vector<double>& beats_s, double duration_s, double rate_hz,
                                      double amp = 0.5) {
  std::vector<float> out(static_cast<std::size_t>(duration_s * rate_hz), 0.0f);
  for (double b : beats_s) add_click(out, rate_hz, b, amp);
  return out;
}

// A drum kit pattern in 4/4 on the given beats: kick (pitch sweep 110 -> 45 Hz) on beats 1 and 3, snare
// (noise, 120 ms) on 2 and 4, closed hi-hat (high noise, 30 ms) on every 8th note, plus a soft sustained
// chord so the signal is never silent between hits.
inline std::vector<float> drum_pattern(const std::vector<double>& beats_s, double duration_s, double rate_hz,
                                       unsigned seed = 7) {
  std::vector<float> out(static_cast<std::size_t>(duration_s * rate_hz), 0.0f);
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  auto add = [&](double t_s, double len_s, auto&& sample) {
    const auto start = static_cast<long>(std::lround(t_s * rate_hz));
    const long len = static_cast<long>(len_s * rate_hz);
    for (long i = 0; i < len && start + i < static_cast<long>(out.size()); ++i)
      if (start + i >= 0) out[static_cast<std::size_t>(start + i)] += static_cast<float>(sample(static_cast<double>(i) / rate_hz));
  };
  double hp_state = 0.0;
  for (std::size_t k = 0; k < beats_s.size(); ++k) {
    const double t = beats_s[k];
    const double next = k + 1 < beats_s.size() ? beats_s[k + 1] : t + (k > 0 ? t - beats_s[k - 1] : 0.5);
    if (k % 2 == 0) {
      double phase = 0.0;
      add(t, 0.25, [&](double s) {
        phase += 2.0 * std::numbers::pi * (45.0 + 65.0 * std::exp(-s / 0.03)) / rate_hz;
        return 0.6 * std::exp(-s / 0.08) * std::sin(phase);
      });
    } else {
      add(t, 0.12, [&](double s) { return 0.3 * std::exp(-s / 0.04) * noise(rng) + 0.2 * std::exp(-s / 0.05) * std::sin(2.0 * std::numbers::pi * 190.0 * s); });
    }
    for (double h : {t, 0.5 * (t + next)}) {
      add(h, 0.03, [&](double s) {
        const double x = noise(rng);
        const double y = x - hp_state;  // first difference: a crude high-pass, enough for a hi-hat
        hp_state = x;
        return 0.08 * std::exp(-s / 0.008) * y;
      });
    }
  }
  for (std::size_t i = 0; i < out.size(); ++i) {
    const double s = static_cast<double>(i) / rate_hz;
    out[i] += static_cast<float>(0.02 * (std::sin(2.0 * std::numbers::pi * 220.0 * s) + std::sin(2.0 * std::numbers::pi * 277.2 * s)));
  }
  return out;
}

}  // namespace cadence::test
