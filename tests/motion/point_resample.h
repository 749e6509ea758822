// Test helper shared by the motion-beat tests: a point clip replayed at another speed.
#pragma once

#include <algorithm>
#include <cmath>

#include "motion/fk.h"

namespace cadence::test {

// Linear resampling of a point clip to `factor` times its speed (factor 1.25: plays 25 % faster), same
// frame time.
inline motion::PointMatrix resample_speed(const motion::PointMatrix& p, double factor) {
  const int n = static_cast<int>(p.rows());
  const int m = static_cast<int>(std::floor((n - 1) / factor)) + 1;
  motion::PointMatrix out(m, p.cols());
  for (int i = 0; i < m; ++i) {
    const double src = std::min(i * factor, n - 1.0);
    const int a = static_cast<int>(std::floor(src));
    const int b = std::min(a + 1, n - 1);
    const double w = src - a;
    out.row(i) = (1.0 - w) * p.row(a) + w * p.row(b);
  }
  return out;
}

}  // namespace cadence::test
