// `cadence dance --repeat-sections` on a song with a real repeat: the repeat dances the source frames of
// its first occurrence, as the plan JSON records them.
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <map>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "audio/audio_file.h"
#include "cli/cli_fixture.h"
#include "cli/cmd_dance.h"
#include "cli/two_part_song.h"
#include "test_support.h"

namespace {

namespace fs = std::filesystem;
using namespace cadence;
using namespace cadence::cli;

}  // namespace

TEST_CASE("cadence dance --repeat-sections: a repeated part dances the knots of its first occurrence",
          "[cli][dance][sections]") {
  test::TempDir dir;
  const std::vector<float> song = test::two_part_song("ABAB", 6);
  audio::write_wav_pcm16(dir / "abab.wav", song, test::kRate);
  const fs::path db = test::source_dir() / "examples" / "db";
  CLI::App app;
  DanceCliOptions options;
  setup_dance(app, options);
  REQUIRE(test::parse_cli(app, {(dir / "abab.wav").string(), "--db", db.string(), "--index", (dir / "index.json").string(),
                                "--skeleton", (db / "cmu_60_01.bvh").string(), "-o", (dir / "d.bvh").string(),
                                "--repeat-sections"}) == -1);
  int code = 0;
  std::string printed;
  {
    test::CaptureStream out(std::cout);
    code = run_dance(options);
    printed = out.buffer.str();
  }
  REQUIRE(code == kExitOk);
  std::ifstream in(dir / "d.plan.json");
  const nlohmann::json plan = nlohmann::json::parse(in);

  // The knots at each music beat: (clip, source beat) the path arrives on (the earlier segment's at a
  // junction) and leaves from (the later segment's).
  std::map<int, std::pair<std::string, int>> arrive, leave;
  bool first_segment = true;
  for (const nlohmann::json& seg : plan["segments"]) {
    const std::vector<int> music = seg["music_beats"].get<std::vector<int>>();
    const std::vector<int> source = seg["source_beats"].get<std::vector<int>>();
    for (std::size_t n = 0; n < music.size(); ++n) {
      if (n > 0 || first_segment) arrive[music[n]] = {seg["clip"].get<std::string>(), source[n]};
      if (n + 1 < music.size()) leave[music[n]] = {seg["clip"].get<std::string>(), source[n]};
    }
    first_segment = false;
  }
  int copies = 0;
  for (const nlohmann::json& sec : plan["music"]["sections"]) {
    if (sec["copied_beats"].is_null()) continue;
    REQUIRE(sec["repeat_of"].get<int>() >= 0);
    const int first = sec["copied_beats"]["first_beat"].get<int>();
    const int source_first = sec["copied_beats"]["source_first_beat"].get<int>();
    const int beats = sec["copied_beats"]["beats"].get<int>();
    INFO("repeat from beat " << first << " of beat " << source_first << ", " << beats << " beats");
    CHECK(beats >= 8);  // most of a 24-beat part
    int compared = 0;
    // Past the first copied knot (which a jump may reach), every knot of the first occurrence is danced
    // again: arrived on up to the last copied beat, left from before it (after the last copied beat the
    // path is free again, so a junction there may leave elsewhere).
    for (int k = 1; k <= beats; ++k)
      for (auto* knots : {&arrive, &leave}) {
        if (knots == &leave && k == beats) continue;
        const auto original = knots->find(source_first + k);
        if (original == knots->end()) continue;
        const auto repeat = knots->find(first + k);
        REQUIRE(repeat != knots->end());
        CHECK(repeat->second == original->second);
        ++compared;
      }
    CHECK(compared >= beats / 2);
    ++copies;
  }
  CHECK(copies >= 1);
  CHECK_THAT(printed, Catch::Contains(std::to_string(copies) + " danced as their first occurrence"));
}

TEST_CASE("cadence dance refuses, before any work, an output that is a clip of the database", "[cli][dance]") {
  test::TempDir dir;
  const fs::path db = dir / "db";
  fs::create_directories(db / "sub");
  const fs::path examples = test::source_dir() / "examples" / "db";
  fs::copy_file(examples / "02_01.bvh", db / "a.bvh");
  fs::copy_file(examples / "02_01.bvh", db / "sub" / "B.BVH");
  const auto bytes = [](const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), {});
  };
  const std::string clip = bytes(db / "a.bvh");
  const std::string music = (test::source_dir() / "examples" / "music" / "dev_hiphop_90.wav").string();
  const std::vector<std::vector<std::string>> cases = {
      {music, "--db", db.string(), "-o", (db / "a.bvh").string()},
      {music, "--db", db.string(), "-o", (dir / "d.bvh").string(), "--plan", (db / "sub" / "B.BVH").string()},
      {music, "--db", db.string(), "-o", (dir / "d.bvh").string(), "--report", (db / "." / "a.bvh").string()},
      {music, "--db", db.string(), "-o", (dir / "d.bvh").string(), "--index", (db / "a.bvh").string()}};
  for (const std::vector<std::string>& args : cases) {
    INFO(args[4] << " " << args.back());
    CLI::App app;
    DanceCliOptions options;
    setup_dance(app, options);
    REQUIRE(test::parse_cli(app, args) == -1);
    CHECK_THROWS_WITH(run_dance(options), Catch::Contains("refusing to overwrite a clip of the database"));
    CHECK(bytes(db / "a.bvh") == clip);
    CHECK(bytes(db / "sub" / "B.BVH") == clip);
    CHECK_FALSE(fs::exists(db / "index.json"));  // refused before annotating the database
    CHECK_FALSE(fs::exists(dir / "d.bvh"));
  }
}
