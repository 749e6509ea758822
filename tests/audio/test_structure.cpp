// Music structure (audio/structure.h) on songs built from known parts: A B A B of different synthetic
// material, so the boundaries and the repeats are known by construction.
#include <catch2/catch.hpp>

#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include "audio/analyze.h"
#include "audio/onset.h"
#include "audio/structure.h"
#include "core/error.h"
#include "synth.h"

namespace {

using cadence::audio::MusicAnalysis;
using cadence::audio::MusicStructure;

constexpr double kRate = 22050.0;

// One kind of musical material: a chord in a given tone colour, and a rhythm section.
struct Material {
  std::vector<double> chord_hz;
  int harmonics = 1;          // partials 1..harmonics (odd_only: 1, 3, 5, ...), amplitude 1 / partial
  bool odd_only = false;
  double note_decay_s = 0.4;  // chord tones restart on every beat and decay
  int drums = 0;              // 0: kick / snare kit, 1: hi-hat 8ths + bass on the bar start, 2: four-on-the-floor sub kick
};

const Material kPiano{{261.63, 329.63, 392.00}, 6, false, 0.4, 0};
const Material kSquare{{369.99, 440.00, 554.37}, 15, true, 0.15, 1};
const Material kPad{{466.16, 587.33, 698.46}, 2, false, 2.0, 2};

void add_tone(std::vector<float>& out, double t0_s, double len_s, double hz, const Material& m, double amp) {
  const auto start = static_cast<long>(std::lround(t0_s * kRate));
  const auto len = static_cast<long>(len_s * kRate);
  for (long i = 0; i < len && start + i < static_cast<long>(out.size()); ++i) {
    const double t = static_cast<double>(i) / kRate;
    double v = 0.0;
    for (int h = 1, n = 0; n < m.harmonics; h += m.odd_only ? 2 : 1, ++n)
      if (h * hz < 0.45 * kRate) v += std::sin(2.0 * std::numbers::pi * h * hz * t) / h;
    const double attack = std::min(1.0, t / 0.005);
    out[static_cast<std::size_t>(start + i)] += static_cast<float>(amp * attack * std::exp(-t / m.note_decay_s) * v);
  }
}

void add_noise(std::vector<float>& out, double t0_s, double len_s, double decay_s, double amp, std::mt19937& rng, bool high) {
  std::normal_distribution<double> noise(0.0, 1.0);
  const auto start = static_cast<long>(std::lround(t0_s * kRate));
  const auto len = static_cast<long>(len_s * kRate);
  double prev = 0.0;
  for (long i = 0; i < len && start + i < static_cast<long>(out.size()); ++i) {
    const double x = noise(rng);
    const double y = high ? x - prev : x;
    prev = x;
    out[static_cast<std::size_t>(start + i)] += static_cast<float>(amp * std::exp(-(static_cast<double>(i) / kRate) / decay_s) * y);
  }
}

// Renders beat k (beat_in_bar in 0..3) of a part in material m.
void render_beat(std::vector<float>& out, double t, double period_s, int beat_in_bar, const Material& m, std::mt19937& rng) {
  for (double hz : m.chord_hz) add_tone(out, t, period_s, hz, m, 0.08);
  switch (m.drums) {
    case 0: {
      cadence::test::add_click(out, kRate, t, beat_in_bar % 2 == 0 ? 0.5 : 0.2, beat_in_bar % 2 == 0 ? 60.0 : 190.0);
      if (beat_in_bar % 2 == 1) add_noise(out, t, 0.12, 0.04, 0.25, rng, false);
      break;
    }
    case 1: {
      add_noise(out, t, 0.03, 0.008, 0.15, rng, true);
      add_noise(out, t + 0.5 * period_s, 0.03, 0.008, 0.1, rng, true);
      if (beat_in_bar == 0) add_tone(out, t, period_s, 55.0, Material{{55.0}, 3, false, 0.3, 1}, 0.4);
      break;
    }
    default: add_tone(out, t, 0.2, 45.0, Material{{45.0}, 1, false, 0.08, 2}, 0.6); break;
  }
}

struct Part {
  const Material* material;
  int bars;
  double tempo_bpm;
};

struct Song {
  std::vector<float> samples;
  MusicAnalysis analysis;              // known beats and downbeats, the tracker's onset envelope
  std::vector<double> boundaries_s;    // part starts after the first
  std::vector<double> bar_s;           // bar length at each boundary (of the part that starts there)
};

// 4/4 parts concatenated on one beat grid, each part's first beat a downbeat; a rendered repeat differs
// from its first occurrence in the noise of its drums.
Song build_song(const std::vector<Part>& parts, unsigned seed = 3) {
  Song song;
  std::mt19937 rng(seed);
  double t = 0.0;
  std::vector<std::pair<double, int>> beat_part;
  for (std::size_t p = 0; p < parts.size(); ++p) {
    if (p > 0) {
      song.boundaries_s.push_back(t);
      song.bar_s.push_back(4.0 * 60.0 / parts[p].tempo_bpm);
    }
    for (int b = 0; b < 4 * parts[p].bars; ++b) {
      beat_part.emplace_back(t, static_cast<int>(p));
      t += 60.0 / parts[p].tempo_bpm;
    }
  }
  const double duration_s = t + 0.5;
  song.samples.assign(static_cast<std::size_t>(duration_s * kRate), 0.0f);
  for (std::size_t k = 0; k < beat_part.size(); ++k) {
    const Part& part = parts[static_cast<std::size_t>(beat_part[k].second)];
    const double period = 60.0 / part.tempo_bpm;
    render_beat(song.samples, beat_part[k].first, period, static_cast<int>(k % 4), *part.material, rng);
    song.analysis.beat_times_s.push_back(beat_part[k].first);
    if (k % 4 == 0) song.analysis.downbeat_times_s.push_back(beat_part[k].first);
  }
  song.analysis.beats_per_bar = 4;
  song.analysis.duration_s = duration_s;
  song.analysis.envelope = cadence::audio::onset_strength(song.samples, kRate);
  return song;
}

struct BoundaryScore {
  int truth = 0, hits = 0, found = 0, true_found = 0;
};

// A true boundary is hit when one found boundary lies within one bar of it; a found boundary is true
// when it lies within one bar of a true one.
void score(const Song& song, const MusicStructure& s, BoundaryScore& total) {
  total.truth += static_cast<int>(song.boundaries_s.size());
  total.found += static_cast<int>(s.boundary_times_s.size());
  for (std::size_t i = 0; i < song.boundaries_s.size(); ++i)
    for (double b : s.boundary_times_s)
      if (std::abs(b - song.boundaries_s[i]) <= song.bar_s[i] + 1e-6) {
        ++total.hits;
        break;
      }
  for (double b : s.boundary_times_s)
    for (std::size_t i = 0; i < song.boundaries_s.size(); ++i)
      if (std::abs(b - song.boundaries_s[i]) <= song.bar_s[i] + 1e-6) {
        ++total.true_found;
        break;
      }
}

std::vector<int> labels(const MusicStructure& s) {
  std::vector<int> out;
  for (const auto& sec : s.sections) out.push_back(sec.label);
  return out;
}

std::vector<int> repeats(const MusicStructure& s) {
  std::vector<int> out;
  for (const auto& sec : s.sections) out.push_back(sec.repeat_of);
  return out;
}

}  // namespace

TEST_CASE("structure: A B A B songs: boundaries within one bar, repeats recognised", "[audio][structure]") {
  const std::vector<std::vector<Part>> songs = {
      {{&kPiano, 4, 120.0}, {&kSquare, 4, 120.0}, {&kPiano, 4, 120.0}, {&kSquare, 4, 120.0}},
      {{&kPad, 4, 96.0}, {&kPiano, 4, 96.0}, {&kPad, 4, 96.0}, {&kPiano, 4, 96.0}},
      {{&kSquare, 8, 140.0}, {&kPad, 4, 140.0}, {&kSquare, 8, 140.0}, {&kPad, 4, 140.0}},
      {{&kPiano, 6, 105.0}, {&kPad, 6, 105.0}, {&kPiano, 6, 105.0}, {&kPad, 6, 105.0}},
  };
  BoundaryScore total;
  int repeats_right = 0;
  for (std::size_t k = 0; k < songs.size(); ++k) {
    const Song song = build_song(songs[k], static_cast<unsigned>(k + 1));
    const MusicStructure s = cadence::audio::analyze_structure(song.samples, kRate, song.analysis);
    score(song, s, total);
    INFO("song " << k << ": " << s.boundary_times_s.size() << " boundaries");
    REQUIRE(s.novelty.size() == song.analysis.beat_times_s.size());
    if (labels(s) == std::vector<int>{0, 1, 0, 1} && repeats(s) == std::vector<int>{-1, -1, 0, 1}) ++repeats_right;
    // Sections cover the song without gaps.
    REQUIRE(s.sections.front().start_s == 0.0);
    REQUIRE(s.sections.back().end_s == Approx(song.analysis.duration_s));
    for (std::size_t i = 1; i < s.sections.size(); ++i) REQUIRE(s.sections[i].start_s == s.sections[i - 1].end_s);
  }
  INFO(total.hits << " of " << total.truth << " boundaries hit; " << total.true_found << " of " << total.found << " found are true");
  CHECK(total.hits >= 0.8 * total.truth);
  CHECK(total.true_found >= 0.8 * total.found);
  CHECK(repeats_right >= 3);
}

TEST_CASE("structure: a tempo change of the same material is a boundary", "[audio][structure]") {
  const Song song = build_song({{&kPiano, 8, 100.0}, {&kPiano, 8, 130.0}});
  const MusicStructure s = cadence::audio::analyze_structure(song.samples, kRate, song.analysis);
  INFO(s.boundary_times_s.size() << " boundaries");
  REQUIRE(!s.boundary_times_s.empty());
  double nearest = 1e9;
  for (double b : s.boundary_times_s) nearest = std::min(nearest, std::abs(b - song.boundaries_s[0]));
  CHECK(nearest <= song.bar_s[0]);
}

TEST_CASE("structure: boundaries are bar starts of the analysis", "[audio][structure]") {
  const Song song = build_song({{&kPiano, 4, 120.0}, {&kSquare, 4, 120.0}, {&kPiano, 4, 120.0}});
  const MusicStructure s = cadence::audio::analyze_structure(song.samples, kRate, song.analysis);
  REQUIRE(!s.boundary_times_s.empty());
  for (double b : s.boundary_times_s) {
    bool on_downbeat = false;
    for (double d : song.analysis.downbeat_times_s) on_downbeat = on_downbeat || std::abs(b - d) < 1e-9;
    CHECK(on_downbeat);
  }
}

TEST_CASE("structure: tracked beats instead of known ones still find the parts", "[audio][structure]") {
  const Song song = build_song({{&kPiano, 4, 120.0}, {&kSquare, 4, 120.0}, {&kPiano, 4, 120.0}, {&kSquare, 4, 120.0}});
  const MusicAnalysis tracked = cadence::audio::analyze_samples(song.samples, kRate);
  REQUIRE(tracked.beat_times_s.size() > 16);
  const MusicStructure s = cadence::audio::analyze_structure(song.samples, kRate, tracked);
  int hits = 0;
  for (std::size_t i = 0; i < song.boundaries_s.size(); ++i)
    for (double b : s.boundary_times_s)
      if (std::abs(b - song.boundaries_s[i]) <= song.bar_s[i]) {
        ++hits;
        break;
      }
  INFO(s.boundary_times_s.size() << " boundaries found");
  CHECK(hits >= 2);
}

TEST_CASE("structure: checkerboard novelty peaks at the edge of two blocks", "[audio][structure]") {
  const int n = 24;
  Eigen::MatrixXd s = Eigen::MatrixXd::Constant(n, n, -1.0);
  s.topLeftCorner(10, 10).setConstant(1.0);
  s.bottomRightCorner(14, 14).setConstant(1.0);
  const std::vector<double> novelty = cadence::audio::checkerboard_novelty(s, 4);
  const auto peak = std::max_element(novelty.begin(), novelty.end()) - novelty.begin();
  CHECK(peak == 10);
  CHECK(novelty[10] == Approx(2.0));    // within mean 1, across mean -1
  CHECK(novelty[5] == Approx(0.0).margin(1e-12));
  REQUIRE_THROWS_WITH(cadence::audio::checkerboard_novelty(s, 0), Catch::Contains("half_width_beats=0"));
}

TEST_CASE("structure: silence gives one section and no boundary", "[audio][structure]") {
  const std::vector<float> silence(static_cast<std::size_t>(5 * kRate), 0.0f);
  const MusicAnalysis analysis = cadence::audio::analyze_samples(silence, kRate);
  const MusicStructure s = cadence::audio::analyze_structure(silence, kRate, analysis);
  REQUIRE(s.sections.size() == 1);
  CHECK(s.sections[0].end_s == Approx(5.0));
  CHECK(s.sections[0].repeat_of == -1);
  CHECK(s.boundary_times_s.empty());
}

TEST_CASE("structure: options are validated with the option's name", "[audio][structure]") {
  using cadence::audio::StructureOptions;
  using cadence::audio::validate_structure_options;
  StructureOptions o;
  REQUIRE_NOTHROW(validate_structure_options(o));
  o.kernel_bars = 0.0;
  REQUIRE_THROWS_WITH(validate_structure_options(o), Catch::Contains("kernel_bars=0"));
  o = {};
  o.rhythm_max_lag_s = 5.0;
  REQUIRE_THROWS_WITH(validate_structure_options(o), Catch::Contains("rhythm_max_lag_s=5"));
  o = {};
  o.chroma_weight = o.timbre_weight = o.rhythm_weight = 0.0;
  REQUIRE_THROWS_WITH(validate_structure_options(o), Catch::Contains("not all 0"));
  REQUIRE_THROWS_WITH(cadence::audio::StructureFeatureProcessor(4000.0), Catch::Contains("sample_rate_hz=4000"));
  Eigen::MatrixXd wrong = Eigen::MatrixXd::Zero(3, 3);
  MusicAnalysis analysis;
  analysis.beat_times_s = {0.0, 0.5};
  REQUIRE_THROWS_WITH(cadence::audio::segment_structure(wrong, analysis), Catch::Contains("expected one row and column per beat (2)"));
}

TEST_CASE("structure: frame features do not depend on the block size", "[audio][structure]") {
  const Song song = build_song({{&kPiano, 2, 120.0}, {&kSquare, 2, 120.0}});
  cadence::audio::StructureFeatureProcessor whole(kRate), blocks(kRate);
  whole.push(song.samples);
  const std::span<const float> all(song.samples);
  for (std::size_t i = 0; i < all.size(); i += 1000) blocks.push(all.subspan(i, std::min<std::size_t>(1000, all.size() - i)));
  const auto a = whole.finish();
  const auto b = blocks.finish();
  REQUIRE(a.chroma.rows() == b.chroma.rows());
  REQUIRE(a.chroma.rows() == static_cast<Eigen::Index>(song.samples.size() / 1103 + 1));  // hop round(22050 / 20) = 1103
  CHECK((a.chroma - b.chroma).cwiseAbs().maxCoeff() == 0.0f);
  CHECK((a.log_mel - b.log_mel).cwiseAbs().maxCoeff() == 0.0f);
  CHECK(a.frames_per_s == Approx(kRate / 1103.0));
}
