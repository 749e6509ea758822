// `cadence analyze`: the song's sections in the JSON and the summary line (audio/structure.h).
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli/cli_fixture.h"
#include "cli/cmd_analyze.h"
#include "test_support.h"

namespace {

namespace fs = std::filesystem;
using namespace cadence;
using namespace cadence::cli;
using Catch::Contains;

constexpr double kRate = 22050.0;

// Part A: a low kick on every beat under a sustained 220 Hz tone; part B: an off-beat high tone burst
// and a 660 Hz square-ish chord. 120 BPM, `bars` bars of 4 beats per part, parts in `order`.
std::vector<float> two_part_song(const std::string& order, int bars) {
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

// The "sections" of an analysis JSON cover [0, duration_s) in order, their names follow their labels,
// and "section_boundaries_s" are the starts of sections 1...
void check_sections_json(const nlohmann::json& j) {
  const double duration_s = j.at("duration_s").get<double>();
  const nlohmann::json& sections = j.at("sections");
  REQUIRE(sections.is_array());
  REQUIRE(!sections.empty());
  CHECK(sections.front().at("start_s").get<double>() == 0.0);
  CHECK(sections.back().at("end_s").get<double>() == Approx(duration_s).margin(1e-9));
  const std::vector<double> boundaries = j.at("section_boundaries_s").get<std::vector<double>>();
  REQUIRE(boundaries.size() + 1 == sections.size());
  for (std::size_t i = 0; i < sections.size(); ++i) {
    const nlohmann::json& s = sections[i];
    CHECK(s.at("end_s").get<double>() > s.at("start_s").get<double>());
    if (i > 0) {
      CHECK(s.at("start_s").get<double>() == sections[i - 1].at("end_s").get<double>());
      CHECK(s.at("start_s").get<double>() == boundaries[i - 1]);
    }
    const int label = s.at("label").get<int>();
    const int repeat_of = s.at("repeat_of").get<int>();
    const std::string name = s.at("name").get<std::string>();
    REQUIRE(!name.empty());
    CHECK(name[0] == static_cast<char>('A' + label));
    if (repeat_of >= 0) {
      REQUIRE(repeat_of < static_cast<int>(i));
      CHECK(sections[static_cast<std::size_t>(repeat_of)].at("label").get<int>() == label);
      CHECK(name.back() == '\'');
    } else {
      CHECK(name.size() == 1);
    }
  }
}

}  // namespace

TEST_CASE("section names: letters by label, a prime per earlier occurrence", "[cli][analyze][sections]") {
  std::vector<audio::Section> sections(5);
  const int labels[] = {0, 1, 0, 1, 0};
  for (std::size_t i = 0; i < 5; ++i) sections[i].label = labels[i];
  CHECK(audio::section_names(sections) == std::vector<std::string>{"A", "B", "A'", "B'", "A''"});
}

TEST_CASE("analysis JSON of an A B A B song holds its sections, consistent", "[cli][analyze][sections]") {
  audio::AnalyzeOptions options;
  options.sections = true;
  const std::vector<float> song = two_part_song("ABAB", 6);
  const audio::MusicAnalysis a = audio::analyze_samples(song, kRate, options, "abab");
  const nlohmann::json j = analysis_json(a, "abab.wav", false);
  check_sections_json(j);
  // The material changes three times: the parts are found, and the second A repeats the first.
  REQUIRE(j["sections"].size() >= 3);
  int repeats = 0;
  for (const nlohmann::json& s : j["sections"]) repeats += s["repeat_of"].get<int>() >= 0 ? 1 : 0;
  CHECK(repeats >= 1);
  const std::string line = sections_summary(a);
  CHECK_THAT(line, Contains("sections: " + std::to_string(j["sections"].size()) + " (A at 0.00 s, B at"));

  options.sections = false;
  CHECK(audio::analyze_samples(song, kRate, options, "abab").sections.empty());
}

TEST_CASE("cadence analyze --json on the bundled music: sections cover the song; the summary names them",
          "[cli][analyze][sections]") {
  test::TempDir dir;
  const fs::path music = test::source_dir() / "examples" / "music" / "dev_hiphop_90.wav";
  CLI::App app;
  AnalyzeCmdOptions options;
  setup_analyze(app, options);
  REQUIRE(test::parse_cli(app, {music.string(), "--json", (dir / "a.json").string()}) == -1);
  std::ostringstream sink;
  std::streambuf* old = std::cout.rdbuf(sink.rdbuf());
  const int code = run_analyze(options);
  std::cout.rdbuf(old);
  REQUIRE(code == kExitOk);
  std::ifstream in(dir / "a.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  check_sections_json(j);
  CHECK_THAT(sink.str(), Contains("sections: " + std::to_string(j["sections"].size()) + " (A at 0.00 s"));
}
