// Small numeric helpers shared by every library, each with one documented behaviour. A caller that
// needs another behaviour (other edges, another percentile convention) says why at the call.
//
//   gaussian_smooth(values, sigma)       Gaussian of sigma samples, truncated at 3 sigma, normalized;
//                                        edges CLAMPED (the first / last sample repeats outwards).
//                                        sigma < 0.25 or fewer than 3 samples: returned unchanged.
//   percentile(values, p)                linear-interpolated percentile, p in [0, 100] (clamped; numpy's
//                                        default "linear"); NaN for an empty input.
//   parabolic_peak_offset(a, b, c)       vertex of the parabola through (-1, a), (0, b), (1, c), relative
//                                        to the middle sample, clamped to [-0.5, 0.5]; 0 when the three
//                                        are collinear. Works for peaks and nadirs alike.
//   backtrack(predecessor, last)         the path that ends at `last` following predecessor links
//                                        (-1 ends it), in forward order: the read-out of a dynamic
//                                        programme (Viterbi) that stored one predecessor per state.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <span>
#include <vector>

namespace cadence {

inline std::vector<double> gaussian_smooth(std::span<const double> values, double sigma_samples) {
  std::vector<double> out(values.begin(), values.end());
  if (sigma_samples < 0.25 || values.size() < 3) return out;
  const int radius = static_cast<int>(std::ceil(3.0 * sigma_samples));
  std::vector<double> kernel(static_cast<std::size_t>(2 * radius + 1));
  double sum = 0.0;
  for (int k = -radius; k <= radius; ++k) {
    const double u = k / sigma_samples;
    kernel[static_cast<std::size_t>(k + radius)] = std::exp(-0.5 * u * u);
    sum += kernel[static_cast<std::size_t>(k + radius)];
  }
  for (double& w : kernel) w /= sum;
  const int n = static_cast<int>(values.size());
  for (int t = 0; t < n; ++t) {
    double acc = 0.0;
    for (int k = -radius; k <= radius; ++k)
      acc += kernel[static_cast<std::size_t>(k + radius)] * values[static_cast<std::size_t>(std::clamp(t + k, 0, n - 1))];
    out[static_cast<std::size_t>(t)] = acc;
  }
  return out;
}

inline double percentile(std::vector<double> values, double p) {
  if (values.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(values.begin(), values.end());
  const double pos = std::clamp(p, 0.0, 100.0) / 100.0 * static_cast<double>(values.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(pos));
  const std::size_t hi = std::min(lo + 1, values.size() - 1);
  const double frac = pos - static_cast<double>(lo);
  return values[lo] + frac * (values[hi] - values[lo]);
}

inline double parabolic_peak_offset(double a, double b, double c) {
  const double curvature = a - 2.0 * b + c;
  if (!(std::abs(curvature) > 0.0)) return 0.0;
  return std::clamp(0.5 * (a - c) / curvature, -0.5, 0.5);
}

inline std::vector<int> backtrack(const std::vector<int>& predecessor, int last) {
  std::vector<int> path;
  for (int i = last; i >= 0; i = predecessor[static_cast<std::size_t>(i)]) path.push_back(i);
  std::reverse(path.begin(), path.end());
  return path;
}

}  // namespace cadence
