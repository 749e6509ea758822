// `cadence beats` and `cadence annotate`: option parsing and what they write, on the bundled clips.
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli/cmd_annotate.h"
#include "cli/cmd_beats.h"
#include "cli_fixture.h"
#include "core/error.h"
#include "motion/annotation.h"
#include "test_support.h"

using namespace cadence;
using Catch::Contains;
namespace fs = std::filesystem;

namespace {

fs::path walk_clip() { return test::source_dir() / "examples" / "db" / "02_01.bvh"; }

std::string read_text(const fs::path& path) {
  std::ifstream in(path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace

TEST_CASE("beats parses its options", "[cli][beats]") {
  CLI::App app;
  const cli::Command beats = cli::add_beats(app);
  REQUIRE(test::parse_cli(app, {"beats", "walk.bvh", "--json", "out.json", "--curve", "c.csv", "--window-s", "0.5",
                                "--method", "velocity", "--component", "2"}) == -1);
  CHECK(beats.app->parsed());
  CHECK(beats.app->get_option("--window-s")->as<double>() == 0.5);
  CHECK(beats.app->get_option("--method")->as<std::string>() == "velocity");
  CLI::App bare;
  cli::add_beats(bare);
  CHECK(test::parse_cli(bare, {"beats"}) == cli::kExitUsage);
}

TEST_CASE("beats rejects a bad method or window with the option named", "[cli][beats]") {
  CHECK_THROWS_WITH(cli::beat_options("pca", 0.5, 0), Contains("--method pca"));
  CHECK_THROWS_AS(cli::beat_options("stpca", -1.0, 0), ParameterError);
  CHECK_THROWS_WITH(cli::beat_options("stpca", -1.0, 0), Contains("window_s"));
}

TEST_CASE("beats writes JSON with the index keys and a curve CSV", "[cli][beats]") {
  test::TempDir dir;
  cli::BeatsOptions o;
  o.file = walk_clip().string();
  o.json_path = (dir / "beats.json").string();
  o.curve_path = (dir / "curve.csv").string();
  {
    test::CaptureStream out(std::cout);
    REQUIRE(cli::run_beats(o) == cli::kExitOk);
    CHECK_THAT(out.buffer.str(), Contains("tempo:") && Contains("BPM"));
  }
  const nlohmann::json j = nlohmann::json::parse(read_text(dir / "beats.json"));
  for (const char* key : {"tempo_bpm", "beat_times_s", "beat_frames", "coarse_beat_frames", "component",
                          "confidence", "sections", "energy_per_beat", "content_hash", "joint_names"})
    CHECK(j.contains(key));
  CHECK(j["frames"] == 343);
  // A walk: about two steps per second (each foot strike is a beat).
  CHECK(j["tempo_bpm"].get<double>() > 90.0);
  CHECK(j["tempo_bpm"].get<double>() < 130.0);
  std::istringstream csv(read_text(dir / "curve.csv"));
  std::string line;
  int lines = 0, beats = 0;
  while (std::getline(csv, line)) {
    if (lines++ == 0) {
      CHECK(line == "frame,time_s,curve,beat,coarse_beat,window_s");
      continue;
    }
    std::vector<std::string> fields;
    std::istringstream row(line);
    for (std::string field; std::getline(row, field, ',');) fields.push_back(field);
    REQUIRE(fields.size() == 6);
    beats += fields[3] == "1";
    // The automatic window at this frame: about one mean period of a walk (a stride, ~1 s).
    CHECK(std::stod(fields[5]) > 0.4);
    CHECK(std::stod(fields[5]) < 4.0);
  }
  CHECK(lines == 344);
  CHECK(beats == static_cast<int>(j["beat_frames"].size()));
  CHECK(j["window_s"].get<double>() > 0.4);
}

TEST_CASE("beats never writes over its input", "[cli][beats]") {
  test::TempDir dir;
  fs::copy_file(walk_clip(), dir / "walk.bvh");
  const std::string before = read_text(dir / "walk.bvh");
  cli::BeatsOptions o;
  o.file = (dir / "walk.bvh").string();
  o.json_path = o.file;
  CHECK_THROWS_WITH(cli::run_beats(o), Contains("refusing to overwrite"));
  CHECK(read_text(dir / "walk.bvh") == before);
}

TEST_CASE("annotate writes the index, reports failures with exit 1, re-uses on the next run", "[cli][annotate]") {
  test::TempDir dir;
  fs::create_directories(dir / "db" / "walks");
  fs::copy_file(walk_clip(), dir / "db" / "walks" / "02_01.bvh");
  fs::copy_file(test::source_dir() / "examples" / "db" / "05_06.bvh", dir / "db" / "05_06.bvh");
  std::ofstream(dir / "db" / "broken.bvh") << "HIERARCHY\nROOT Hips\n";
  cli::AnnotateCliOptions o;
  o.directory = (dir / "db").string();
  o.output = (dir / "index.json").string();
  o.jobs = 2;
  {
    test::CaptureStream out(std::cout), err(std::cerr);
    CHECK(cli::run_annotate(o) == cli::kExitBadInput);
    CHECK_THAT(err.buffer.str(), Contains("error:") && Contains("broken.bvh"));
    CHECK_THAT(out.buffer.str(), Contains("annotated 2, re-used 0, failed 1 of 3"));
    CHECK(err.buffer.str().find("annotate [") == std::string::npos);  // no progress bar off a terminal
  }
  const motion::MotionIndex index = motion::load_index(dir / "index.json");
  REQUIRE(index.clips.size() == 3);
  CHECK(index.find("walks/02_01.bvh") != nullptr);
  CHECK_THAT(index.find("broken.bvh")->error, Contains("broken.bvh"));
  {
    test::CaptureStream out(std::cout), err(std::cerr);
    CHECK(cli::run_annotate(o) == cli::kExitBadInput);
    CHECK_THAT(out.buffer.str(), Contains("annotated 0, re-used 2, failed 1 of 3"));
  }
  fs::remove(dir / "db" / "broken.bvh");
  test::CaptureStream out(std::cout);
  CHECK(cli::run_annotate(o) == cli::kExitOk);
  CHECK_THAT(out.buffer.str(), Contains("re-used 2, failed 0 of 2"));
}
