#include <cmath>
#include <vector>

#include <catch2/catch.hpp>

#include "audio/stft.h"
#include "core/error.h"

using cadence::audio::StftOptions;
using cadence::audio::StftProcessor;
using cadence::audio::stft_magnitudes;

TEST_CASE("a full-scale sine at a bin centre has magnitude 1 in that bin", "[audio][stft]") {
  const int n = 1024;
  const int bin = 40;
  std::vector<float> x(8 * n);
  for (std::size_t i = 0; i < x.size(); ++i) x[i] = static_cast<float>(std::sin(2.0 * M_PI * bin * static_cast<double>(i) / n));
  const Eigen::MatrixXf m = stft_magnitudes(x, {n, 256});
  const Eigen::Index mid = m.rows() / 2;
  Eigen::Index arg = 0;
  m.row(mid).maxCoeff(&arg);
  CHECK(arg == bin);
  CHECK(m(mid, bin) == Approx(1.0f).epsilon(1e-3));
  CHECK(m(mid, bin + 5) < 1e-3f);
}

TEST_CASE("frame i is centred on sample i * hop and n samples give n / hop + 1 frames", "[audio][stft]") {
  std::vector<float> x(10000, 0.0f);
  x[5000] = 1.0f;  // an impulse: the frame centred on it has the flattest, largest spectrum
  const Eigen::MatrixXf m = stft_magnitudes(x, {512, 100});
  CHECK(m.rows() == 10000 / 100 + 1);
  Eigen::Index arg = 0;
  m.col(10).maxCoeff(&arg);
  CHECK(arg == 50);
}

TEST_CASE("streaming in odd blocks equals one push", "[audio][stft]") {
  std::vector<float> x(5000);
  for (std::size_t i = 0; i < x.size(); ++i) x[i] = static_cast<float>(std::sin(0.01 * static_cast<double>(i * i % 997)));
  const Eigen::MatrixXf whole = stft_magnitudes(x, {256, 64});
  std::vector<std::vector<float>> rows;
  StftProcessor stft({256, 64}, [&](std::size_t, std::span<const float> mags) { rows.emplace_back(mags.begin(), mags.end()); });
  for (std::size_t start = 0; start < x.size(); start += 333)
    stft.push(std::span<const float>(x).subspan(start, std::min<std::size_t>(333, x.size() - start)));
  stft.finish();
  REQUIRE(static_cast<Eigen::Index>(rows.size()) == whole.rows());
  for (std::size_t r = 0; r < rows.size(); r += 7)
    for (std::size_t k = 0; k < rows[r].size(); k += 5) CHECK(rows[r][k] == Approx(whole(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(k))).margin(1e-5));
}

TEST_CASE("bad STFT options are rejected with the option's name", "[audio][stft]") {
  REQUIRE_THROWS_WITH(StftProcessor({15, 4}, nullptr), Catch::Contains("fft_size=15"));
  REQUIRE_THROWS_WITH(StftProcessor({256, 0}, nullptr), Catch::Contains("hop_length_samples=0"));
  REQUIRE_THROWS_WITH(StftProcessor({256, 512}, nullptr), Catch::Contains("hop_length_samples=512"));
}
