// cli/markers.h and `cadence analyze --markers`: bar.beat numbering on beat grids built by hand, the
// Audacity label track checked line by line against the format's definition (Audacity manual,
// "Importing and Exporting Labels": start<TAB>end<TAB>label, seconds, start == end for a point label),
// and the CSV's frames against the beat times.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli/cmd_analyze.h"
#include "cli/markers.h"
#include "cli_fixture.h"
#include "core/error.h"
#include "test_support.h"

using namespace cadence;
using namespace cadence::cli;
using Catch::Contains;
namespace fs = std::filesystem;

namespace {

// Beats every period_s from first_s.
std::vector<double> beat_grid(int count, double first_s, double period_s) {
  std::vector<double> t;
  for (int i = 0; i < count; ++i) t.push_back(first_s + i * period_s);
  return t;
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

std::vector<std::string> split(const std::string& line, char sep) {
  std::vector<std::string> fields;
  std::string field;
  std::istringstream in(line);
  while (std::getline(in, field, sep)) fields.push_back(field);
  if (!line.empty() && line.back() == sep) fields.emplace_back();
  return fields;
}

// Checks one Audacity label file against the format: every line has exactly three tab-separated
// fields, the first two are decimal seconds (no exponent, no sign), start <= end, the label is not
// empty; no line starts with '\' (the optional frequency lines we do not write); the text ends with a
// newline. Returns the (start, end, label) triples.
// True when `field` is decimal seconds with exactly six fraction digits: [0-9]+ '.' [0-9]{6}.
// (Written by hand: std::regex trips GCC 12's -Wmaybe-uninitialized inside libstdc++ under ASan.)
bool is_six_decimal_seconds(const std::string& field) {
  const std::size_t dot = field.find('.');
  if (dot == std::string::npos || dot == 0 || field.size() - dot - 1 != 6) return false;
  for (std::size_t i = 0; i < field.size(); ++i)
    if (i != dot && (field[i] < '0' || field[i] > '9')) return false;
  return true;
}

struct Label {
  double start_s, end_s;
  std::string text;
};
std::vector<Label> parse_audacity_labels(const std::string& text) {
  REQUIRE((text.empty() || text.back() == '\n'));
  std::vector<Label> labels;
  for (const std::string& line : lines_of(text)) {
    INFO("line: " << line);
    REQUIRE(!line.empty());
    REQUIRE(line.front() != '\\');
    REQUIRE(line.find('\r') == std::string::npos);
    const std::vector<std::string> f = split(line, '\t');
    REQUIRE(f.size() == 3);
    REQUIRE(is_six_decimal_seconds(f[0]));
    REQUIRE(is_six_decimal_seconds(f[1]));
    REQUIRE(!f[2].empty());
    Label l{std::stod(f[0]), std::stod(f[1]), f[2]};
    REQUIRE(l.start_s <= l.end_s);
    labels.push_back(l);
  }
  return labels;
}

std::string read_text(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace

TEST_CASE("bar.beat numbering follows the downbeats, pick-ups count back", "[cli][markers]") {
  // 4/4 with two pick-up beats: downbeats at beats 2, 6, 10.
  const std::vector<double> beats = beat_grid(12, 0.25, 0.5);
  const std::vector<double> downbeats = {beats[2], beats[6], beats[10]};
  const std::vector<BeatMarker> m = beat_markers(beats, downbeats, 4);
  REQUIRE(m.size() == beats.size());
  const std::vector<std::string> expected = {"0.3", "0.4", "1.1", "1.2", "1.3", "1.4",
                                             "2.1", "2.2", "2.3", "2.4", "3.1", "3.2"};
  for (std::size_t i = 0; i < m.size(); ++i) {
    CHECK(m[i].label == expected[i]);
    CHECK(m[i].time_s == beats[i]);
    CHECK(m[i].kind == (i == 2 || i == 6 || i == 10 ? MarkerKind::downbeat : MarkerKind::beat));
  }
  CHECK(m[0].bar == 0);
  CHECK(m[0].beat == 3);
}

TEST_CASE("a long pick-up reaches back into bar -1; an irregular bar keeps counting", "[cli][markers]") {
  const std::vector<double> beats = beat_grid(10, 0.0, 0.4);
  // 3/4, five pick-ups, then a 5-beat bar.
  const std::vector<BeatMarker> m = beat_markers(beats, {beats[5] + 1e-4}, 3);
  CHECK(m[0].label == "-1.2");
  CHECK(m[1].label == "-1.3");
  CHECK(m[2].label == "0.1");
  CHECK(m[4].label == "0.3");
  CHECK(m[5].label == "1.1");
  CHECK(m[5].kind == MarkerKind::downbeat);  // the downbeat went to its nearest beat
  CHECK(m[9].label == "1.5");
}

TEST_CASE("without a meter the label is the beat number; no beats give no markers", "[cli][markers]") {
  const std::vector<BeatMarker> m = beat_markers(beat_grid(3, 1.0, 0.5), {}, 0);
  REQUIRE(m.size() == 3);
  CHECK(m[2].label == "3");
  CHECK(m[2].bar == 0);
  CHECK(m[2].beat == 3);
  CHECK(beat_markers({}, {1.0}, 4).empty());
}

TEST_CASE("segment starts name the nearest beat and outrank downbeats", "[cli][markers]") {
  const std::vector<double> beats = beat_grid(8, 0.5, 0.5);
  std::vector<BeatMarker> m = beat_markers(beats, {beats[0], beats[4]}, 4);
  m = with_starts(std::move(m), {{0.0, "salsa"}, {beats[4] + 0.1, "walk\tfast"}, {beats[6], "hop"}},
                  MarkerKind::segment);
  CHECK(m[0].label == "1.1 salsa");
  CHECK(m[0].kind == MarkerKind::segment);
  CHECK(m[4].label == "2.1 walk fast");  // no tab inside a label
  CHECK(m[6].label == "2.3 hop");
  CHECK(m[6].kind == MarkerKind::segment);
  CHECK(m[5].kind == MarkerKind::beat);
  CHECK(std::string(marker_kind_name(m[6].kind)) == "segment");
}

TEST_CASE("the Audacity label track follows the format's definition", "[cli][markers]") {
  const std::vector<double> beats = {0.123456789, 0.6, 1.1, 1.6, 12.25};
  std::ostringstream out;
  write_audacity_labels(out, beat_markers(beats, {0.6, 12.25}, 4));
  const std::vector<Label> labels = parse_audacity_labels(out.str());
  REQUIRE(labels.size() == beats.size());
  for (std::size_t i = 0; i < beats.size(); ++i) {
    CHECK(labels[i].start_s == Approx(beats[i]).margin(5e-7));
    CHECK(labels[i].end_s == labels[i].start_s);  // point labels
  }
  CHECK(labels[0].text == "0.4");
  CHECK(labels[1].text == "1.1");
  CHECK(labels[4].text == "2.1");
}

TEST_CASE("CSV frames are the nearest frames to the beat times", "[cli][markers]") {
  const std::vector<double> beats = {0.0, 0.51, 1.049, 2.0};
  std::ostringstream out;
  write_marker_csv(out, beat_markers(beats, {0.51}, 3), 24.0);
  const std::vector<std::string> lines = lines_of(out.str());
  REQUIRE(lines.size() == beats.size() + 1);
  CHECK(lines[0] == "time_s,frame,bar,beat,kind");
  CHECK(lines[1] == "0.000000,0,0,3,beat");
  CHECK(lines[2] == "0.510000,12,1,1,downbeat");  // 12.24 frames
  CHECK(lines[3] == "1.049000,25,1,2,beat");      // 25.176 frames
  CHECK(lines[4] == "2.000000,48,1,3,beat");
  REQUIRE_THROWS_AS(write_marker_csv(out, {}, 0.0), ParameterError);
}

TEST_CASE("analyze --markers accepts .txt and .csv only", "[cli][markers]") {
  CHECK(marker_format("a/b.TXT", "--markers") == MarkerFormat::audacity_labels);
  CHECK(marker_format("b.csv", "--markers") == MarkerFormat::csv);
  REQUIRE_THROWS_WITH(marker_format("beats.json", "--markers"),
                      Contains("--markers beats.json: unknown marker format"));
}

TEST_CASE("cadence analyze --markers writes both formats for the bundled music", "[cli][markers][analyze]") {
  test::TempDir dir;
  const fs::path music = test::source_dir() / "examples" / "music" / "dev_hiphop_90.wav";
  CLI::App app;
  AnalyzeCmdOptions options;
  setup_analyze(app, options);
  REQUIRE(test::parse_cli(app, {music.string(), "--markers", (dir / "beats.txt").string(), "--markers",
                                (dir / "beats.csv").string(), "--fps", "25", "--json",
                                (dir / "a.json").string()}) == -1);
  {
    std::ostringstream sink;
    std::streambuf* old = std::cout.rdbuf(sink.rdbuf());
    const int code = run_analyze(options);
    std::cout.rdbuf(old);
    REQUIRE(code == kExitOk);
  }
  const nlohmann::json analysis = nlohmann::json::parse(read_text(dir / "a.json"));
  const std::vector<double> beats = analysis["beat_times_s"].get<std::vector<double>>();
  const std::vector<double> downbeats = analysis["downbeat_times_s"].get<std::vector<double>>();
  REQUIRE(beats.size() > 10);

  const std::vector<Label> labels = parse_audacity_labels(read_text(dir / "beats.txt"));
  REQUIRE(labels.size() == beats.size());
  for (std::size_t i = 0; i < beats.size(); ++i) CHECK(labels[i].start_s == Approx(beats[i]).margin(5e-7));

  const std::vector<std::string> rows = lines_of(read_text(dir / "beats.csv"));
  REQUIRE(rows.size() == beats.size() + 1);
  CHECK(rows[0] == "time_s,frame,bar,beat,kind");
  std::size_t downbeat_rows = 0;
  for (std::size_t i = 0; i < beats.size(); ++i) {
    const std::vector<std::string> f = split(rows[i + 1], ',');
    REQUIRE(f.size() == 5);
    const double time_s = std::stod(f[0]);
    CHECK(time_s == Approx(beats[i]).margin(5e-7));
    // The frame at 25 fps lies within half a frame of the beat.
    CHECK(std::abs(std::stol(f[1]) / 25.0 - beats[i]) <= 0.5 / 25.0 + 1e-9);
    if (f[4] == "downbeat") {
      ++downbeat_rows;
      CHECK(f[3] == "1");
    }
  }
  CHECK(downbeat_rows == downbeats.size());
}

TEST_CASE("cadence analyze refuses an unknown --markers format before analyzing", "[cli][markers][analyze]") {
  CLI::App app;
  AnalyzeCmdOptions options;
  setup_analyze(app, options);
  const fs::path music = test::source_dir() / "examples" / "music" / "dev_hiphop_90.wav";
  REQUIRE(test::parse_cli(app, {music.string(), "--markers", "out.mid"}) == -1);
  REQUIRE_THROWS_WITH(run_analyze(options), Contains("--markers out.mid: unknown marker format"));
  CLI::App app2;
  AnalyzeCmdOptions options2;
  setup_analyze(app2, options2);
  CHECK(test::parse_cli(app2, {music.string(), "--markers", "a.csv", "--fps", "0"}) == kExitUsage);
}
