#include <catch2/catch.hpp>

#include <iostream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "cli/cmd_inspect.h"
#include "cli_fixture.h"
#include "core/error.h"
#include "motion/bvh.h"
#include "test_support.h"

using namespace cadence;
using Catch::Contains;

TEST_CASE("inspect parses FILE and --json", "[cli][inspect]") {
  CLI::App app;
  const cli::Command inspect = cli::add_inspect(app);
  REQUIRE(test::parse_cli(app, {"inspect", "--json", "walk.bvh"}) == -1);
  CHECK(inspect.app->parsed());
  CHECK(inspect.app->get_option("file")->as<std::string>() == "walk.bvh");
  CHECK(inspect.app->get_option("--json")->as<bool>());
}

TEST_CASE("inspect without a file is a usage error", "[cli][inspect]") {
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{"inspect"}, std::vector<std::string>{"inspect", "a.bvh", "--nope"}}) {
    CLI::App app;
    cli::add_inspect(app);  // the Command is dropped on purpose: the App must keep the options alive
    CHECK(test::parse_cli(app, args) == cli::kExitUsage);
  }
}

TEST_CASE("inspect --json reports the clip with units in the keys", "[cli][inspect]") {
  const auto path = test::fixture("two_joint.bvh");
  const motion::Motion m = motion::read_bvh(path);
  const nlohmann::json j = cli::inspect_json(m, path.string());
  CHECK(j["joint_count"] == 2);
  CHECK(j["end_site_count"] == 1);
  CHECK(j["channel_count"] == 9);
  CHECK(j["frame_count"] == 3);
  CHECK(j["frame_time_s"].get<double>() == 0.0333333);
  CHECK(j["fps"].get<double>() == Approx(1.0 / 0.0333333));
  CHECK(j["duration_s"].get<double>() == Approx(2 * 0.0333333));
  CHECK(j["character_height_file_units"].get<double>() == Approx(15.0));
  CHECK(j["up_axis"] == "Y");
  CHECK(j["rotation_orders"]["ZXY"] == 1);
  CHECK(j["rotation_orders"]["ZYX"] == 1);
  REQUIRE(j["joints"].size() == 2);
  CHECK(j["joints"][1]["name"] == "Chest");
  CHECK(j["joints"][1]["parent"] == "Hips");
  CHECK(j["joints"][0]["parent"].is_null());
  CHECK(j["joints"][1]["channels"][0] == "Zrotation");
  CHECK(j["joints"][1]["end_sites"] == 1);
}

TEST_CASE("inspect text lists the tree, orders, frames, timing, height and up axis", "[cli][inspect]") {
  const auto path = test::fixture("quirks.bvh");
  const std::string text = cli::inspect_text(motion::read_bvh(path), "quirks.bvh");
  CHECK_THAT(text, Contains("joints:      4 (+ 2 End Sites)"));
  CHECK_THAT(text, Contains("channels:    19 per frame; rotation orders: YXZ x1, ZXY x1, XZY x1, XYZ x1"));
  CHECK_THAT(text, Contains("frames:      2\n"));
  CHECK_THAT(text, Contains("frame time:  0.0083333 s"));
  CHECK_THAT(text, Contains("up axis:"));
  CHECK_THAT(text, Contains("\n    Arm  (6 channels, position XYZ, rotation ZXY)"));
  CHECK_THAT(text, Contains("\n      Hand  (4 channels, position Y, rotation XZY)"));
}

TEST_CASE("run_inspect prints the summary and reports bad files by exception", "[cli][inspect]") {
  cli::InspectOptions options;
  options.file = test::fixture("two_joint.bvh").string();
  options.json = true;
  {
    test::CaptureStream capture(std::cout);
    CHECK(cli::run_inspect(options) == cli::kExitOk);
    const nlohmann::json j = nlohmann::json::parse(capture.buffer.str());
    CHECK(j["frame_count"] == 3);
  }
  options.file = test::fixture("bad_duplicate.bvh").string();
  REQUIRE_THROWS_AS(cli::run_inspect(options), ParseError);
  options.file = test::fixture("missing.bvh").string();
  REQUIRE_THROWS_AS(cli::run_inspect(options), IoError);
}
