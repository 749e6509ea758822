// A synthetic song of two parts of different material in a given order (e.g. "ABAB"), for the
// structure tests of the CLI (`cadence analyze` sections, `cadence dance --repeat-sections`).
#pragma once

#include <cmath>
#include <numbers>
#include <string>
#include <vector>

namespace cadence::test {

constexpr double kRate = 22050.0;

// Part A: a low kick on every beat under a sustained 220 Hz tone; part B: an off-beat high tone burst
// and a 660 Hz square-ish chord. 120 BPM, `bars` bars of 4 beats per part, parts in `order`.
inline std::vector<float> two_part_song(const std::string& order, int bars) {
  const double period_s = 0.5;
  const std::size_t per_part = static_cast<std::size_t>(bars * 4 * period_s * kRate);
  std::vector<float> out(per_part * order.size() + static_cast<std::size_t>(0.5 * kRate), 0.0f);
  for (std::size_t p = 0; p < order.size(); ++p) {
    const bool a = order[p] == 'A';
    for (std::size_t i = 0; i < per_part; ++i) {
      const double t = static_cast<double>(i) / kRate;
      const double in_beat = std::fmod(t, period_s);
      double v = 0.0;
      if (a) {
        v += 0.15 * std::sin(2.0 * std::numbers::pi * 220.0 * t);
        v += 0.6 * std::exp(-in_beat / 0.03) * std::sin(2.0 * std::numbers::pi * 60.0 * in_beat);
      } else {
        for (int h = 1; h <= 7; h += 2) v += 0.12 / h * std::sin(2.0 * std::numbers::pi * 660.0 * h * t);
        const double off = std::fmod(t + 0.5 * period_s, period_s);
        v += 0.4 * std::exp(-off / 0.01) * std::sin(2.0 * std::numbers::pi * 3000.0 * off);
        v += 0.5 * std::exp(-in_beat / 0.01) * std::sin(2.0 * std::numbers::pi * 1500.0 * in_beat);
      }
      out[p * per_part + i] = static_cast<float>(v);
    }
  }
  return out;
}

}  // namespace cadence::test
