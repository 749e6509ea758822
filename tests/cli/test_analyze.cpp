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
#include "cli/two_part_song.h"
#include "test_support.h"

namespace {

namespace fs = std::filesystem;
using namespace cadence;
using namespace cadence::cli;
using Catch::Contains;

using test::kRate;
using test::two_part_song;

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
  int code = 0;
  std::string printed;
  {
    test::CaptureStream out(std::cout);
    code = run_analyze(options);
    printed = out.buffer.str();
  }
  REQUIRE(code == kExitOk);
  std::ifstream in(dir / "a.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  check_sections_json(j);
  CHECK_THAT(printed, Contains("sections: " + std::to_string(j["sections"].size()) + " (A at 0.00 s"));
}
