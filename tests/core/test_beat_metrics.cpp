#include <cmath>
#include <vector>

#include <catch2/catch.hpp>

#include "core/beat_metrics.h"

using namespace cadence;

TEST_CASE("nearest offsets are signed and pick the closer neighbour", "[core][metrics]") {
  const std::vector<double> ref = {1.0, 2.0, 3.0};
  const std::vector<double> est = {1.05, 1.9, 3.5, 2.95};
  const auto d = nearest_offsets_s(ref, est);
  REQUIRE(d.size() == 3);
  CHECK(d[0] == Approx(0.05));
  CHECK(d[1] == Approx(-0.10));
  CHECK(d[2] == Approx(-0.05));
  const auto none = nearest_offsets_s(ref, {});
  CHECK(std::isnan(none[1]));
}

TEST_CASE("share matched counts reference beats within the tolerance", "[core][metrics]") {
  const std::vector<double> ref = {1.0, 2.0, 3.0, 4.0};
  CHECK(share_matched(ref, {1.06, 2.2, 2.93, 5.0}, 0.07) == Approx(0.5));
  CHECK(share_matched(ref, {}, 0.07) == 0.0);
  CHECK(share_matched({}, {1.0}, 0.07) == 0.0);
}

TEST_CASE("F-measure matches one to one (a beat is not counted twice)", "[core][metrics]") {
  const std::vector<double> ref = {1.0, 2.0, 3.0, 4.0};
  CHECK(beat_f_measure(ref, ref) == Approx(1.0));
  // Two estimates near one reference beat: one hit, P = 1/2, R = 1/4, F = 1/3.
  CHECK(beat_f_measure(ref, {1.01, 1.02}, 0.07) == Approx(1.0 / 3.0));
  // Double-tempo estimate 1.0, 1.5, ..., 4.0: all 4 reference beats hit, P = 4/7, R = 1, F = 8/11.
  std::vector<double> doubled;
  for (int k = 0; k <= 6; ++k) doubled.push_back(1.0 + 0.5 * k);
  CHECK(beat_f_measure(ref, doubled, 0.07) == Approx(8.0 / 11.0));
  CHECK(beat_f_measure(ref, {}, 0.07) == 0.0);
  // Greedy sweep finds the maximum matching where a naive nearest assignment would collide.
  CHECK(count_one_to_one_matches({1.0, 1.1}, {1.05, 1.16}, 0.07) == 2);
}

TEST_CASE("trim_beats drops the first seconds", "[core][metrics]") {
  const auto kept = trim_beats({0.5, 4.99, 5.0, 7.0}, 5.0);
  REQUIRE(kept.size() == 2);
  CHECK(kept[0] == 5.0);
}

TEST_CASE("beat alignment score is 1 on exact alignment and falls as a Gaussian", "[core][metrics]") {
  const std::vector<double> beats = {1.0, 2.0, 3.0};
  CHECK(beat_alignment_score(beats, beats, 0.05) == Approx(1.0));
  const double sigma = 0.05;
  std::vector<double> shifted = {1.05, 2.05, 3.05};
  CHECK(beat_alignment_score(beats, shifted, sigma) == Approx(std::exp(-0.5)));
  CHECK(beat_alignment_score(beats, {}, sigma) == 0.0);
  // Direction matters: over a dense list against a sparse one, most beats are far.
  CHECK(beat_alignment_score({1.0, 1.5, 2.0}, {1.0, 2.0}, sigma) < beat_alignment_score({1.0, 2.0}, {1.0, 1.5, 2.0}, sigma));
}
