#include <cmath>
#include <vector>

#include <catch2/catch.hpp>

#include "core/numerics.h"

using namespace cadence;

TEST_CASE("gaussian smoothing keeps constants at the clamped edges", "[core][numerics]") {
  const std::vector<double> flat(20, 3.0);
  for (double v : gaussian_smooth(flat, 2.0)) CHECK(v == Approx(3.0));
  // A step: with clamped edges the first sample stays at the low level's side, never pulled to 0.
  std::vector<double> step(40, 1.0);
  for (std::size_t i = 20; i < step.size(); ++i) step[i] = 2.0;
  const std::vector<double> s = gaussian_smooth(step, 3.0);
  CHECK(s.front() == Approx(1.0));
  CHECK(s.back() == Approx(2.0));
  CHECK(s[19] > 1.0);
  CHECK(s[19] < 1.5);
  CHECK(s[20] > 1.5);
}

TEST_CASE("gaussian smoothing leaves tiny sigmas and short inputs unchanged", "[core][numerics]") {
  const std::vector<double> x = {1.0, 5.0, 2.0, 7.0};
  CHECK(gaussian_smooth(x, 0.2) == x);
  CHECK(gaussian_smooth(std::vector<double>{1.0, 9.0}, 5.0) == std::vector<double>{1.0, 9.0});
}

TEST_CASE("percentile interpolates like numpy", "[core][numerics]") {
  CHECK(percentile({1.0, 2.0, 3.0, 4.0}, 50.0) == Approx(2.5));
  CHECK(percentile({4.0, 1.0, 3.0, 2.0}, 95.0) == Approx(3.85));
  CHECK(percentile({7.0}, 99.0) == 7.0);
  CHECK(percentile({1.0, 2.0}, 150.0) == 2.0);
  CHECK(std::isnan(percentile({}, 50.0)));
}

TEST_CASE("parabolic peak offset finds the vertex of peaks and nadirs", "[core][numerics]") {
  // y = -(x - 0.3)^2 sampled at -1, 0, 1.
  auto f = [](double x) { return -(x - 0.3) * (x - 0.3); };
  CHECK(parabolic_peak_offset(f(-1), f(0), f(1)) == Approx(0.3));
  auto g = [](double x) { return (x + 0.2) * (x + 0.2) + 4.0; };
  CHECK(parabolic_peak_offset(g(-1), g(0), g(1)) == Approx(-0.2));
  CHECK(parabolic_peak_offset(1.0, 2.0, 3.0) == 0.0);  // collinear
  CHECK(parabolic_peak_offset(0.0, 1.0, 10.0) == -0.5);  // vertex at -0.625, clamped
}

TEST_CASE("backtrack follows predecessors to the start", "[core][numerics]") {
  const std::vector<int> predecessor = {-1, 0, 0, 2, 1, 3};
  CHECK(backtrack(predecessor, 5) == std::vector<int>{0, 2, 3, 5});
  CHECK(backtrack(predecessor, 4) == std::vector<int>{0, 1, 4});
  CHECK(backtrack(predecessor, -1).empty());
}
