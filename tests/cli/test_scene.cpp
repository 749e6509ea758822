// `cadence scene` without a working Blender (cli/blend_scene.h): each failure is an error naming
// --blender, and nothing is left in the output's folder; the unit guess; the script lookup. The scene
// itself is checked by headless Blender in tests/blender.
#include <catch2/catch.hpp>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include <sys/stat.h>

#include "cli/blend_scene.h"
#include "cli/cmd_scene.h"
#include "cli_fixture.h"
#include "core/error.h"
#include "motion/bvh.h"
#include "test_support.h"

using namespace cadence;
using namespace cadence::cli;
using Catch::Contains;
namespace fs = std::filesystem;

namespace {

fs::path demo_music() { return test::source_dir() / "examples" / "music" / "dev_hiphop_90.wav"; }
fs::path walk_clip() { return test::source_dir() / "examples" / "db" / "02_01.bvh"; }

// An executable shell script in dir standing in for Blender.
fs::path fake_blender(const fs::path& dir, const std::string& body) {
  const fs::path path = dir / "fake-blender";
  std::ofstream(path) << "#!/bin/sh\n" << body << "\n";
  fs::permissions(path, fs::perms::owner_all);
  return path;
}

int entries(const fs::path& dir) {
  int n = 0;
  for (const auto& e : fs::directory_iterator(dir)) n += e.path().filename() != "fake-blender";
  return n;
}

// Runs `cadence scene` on the walk clip and the demo music into dir/out.blend with --blender blender.
void run_scene_with(const test::TempDir& dir, const std::string& blender) {
  CLI::App app;
  SceneCmdOptions options;
  setup_scene(app, options);
  REQUIRE(test::parse_cli(app, {"--motion", walk_clip().string(), "--music", demo_music().string(), "-o",
                                (dir / "out.blend").string(), "--blender", blender}) == -1);
  run_scene(options);
}

// Sets an environment variable for the scope, restoring the old value after.
struct ScopedEnv {
  std::string name, old;
  bool had;
  ScopedEnv(std::string n, const char* value) : name(std::move(n)) {
    const char* o = std::getenv(name.c_str());
    had = o != nullptr;
    if (had) old = o;
    ::setenv(name.c_str(), value, 1);
  }
  ~ScopedEnv() {
    if (had)
      ::setenv(name.c_str(), old.c_str(), 1);
    else
      ::unsetenv(name.c_str());
  }
};

}  // namespace

TEST_CASE("scene: a missing --blender is named and nothing is written", "[cli][scene]") {
  test::TempDir dir;
  REQUIRE_THROWS_WITH(run_scene_with(dir, (dir / "no-such-blender").string()),
                      Contains("--blender") && Contains("no-such-blender: not an executable file"));
  CHECK(entries(dir.path) == 0);
}

TEST_CASE("scene: no blender on PATH says how to get one", "[cli][scene]") {
  test::TempDir dir;
  const ScopedEnv path("PATH", dir.path.c_str());
  REQUIRE_THROWS_WITH(find_blender("", "scene"), Contains("no `blender` on PATH") && Contains("--blender PATH"));
}

TEST_CASE("scene: a failing Blender gives its exit code and output, nothing half-written", "[cli][scene]") {
  test::TempDir dir;
  const fs::path blender = fake_blender(dir.path, "echo 'Error: cannot read'; exit 7");
  REQUIRE_THROWS_WITH(run_scene_with(dir, blender.string()),
                      Contains("--blender") && Contains("exit code 7") && Contains("Error: cannot read"));
  CHECK(entries(dir.path) == 0);
}

TEST_CASE("scene: a Blender the script calls too old passes its message on", "[cli][scene]") {
  test::TempDir dir;
  const fs::path blender = fake_blender(
      dir.path, "echo 'cadence-scene: FAILED: Blender 2.79 is too old: the Cadence scene needs Blender 3.0 or newer'; "
                "exit 3");
  REQUIRE_THROWS_WITH(run_scene_with(dir, blender.string()),
                      Contains("--blender") && Contains("Blender 2.79 is too old"));
  CHECK(entries(dir.path) == 0);
}

TEST_CASE("scene: a program that is not Blender is refused", "[cli][scene]") {
  test::TempDir dir;
  const fs::path blender = fake_blender(dir.path, "exit 0");
  REQUIRE_THROWS_WITH(run_scene_with(dir, blender.string()),
                      Contains("did not build the scene") && Contains("--blender"));
  CHECK(entries(dir.path) == 0);
}

TEST_CASE("scene: the output must be a .blend and never an input", "[cli][scene]") {
  test::TempDir dir;
  const motion::Motion walk = motion::read_bvh(walk_clip());
  REQUIRE_THROWS_WITH(write_blend_scene(dir / "out.bvh", walk, walk_clip(), demo_music(), {}, {}),
                      Contains("must end in .blend"));
  CHECK(entries(dir.path) == 0);
}

TEST_CASE("scene: metres per unit from the character's height", "[cli][scene]") {
  // A chain standing along Y: hips, then a 'head' `height` above them.
  auto standing = [](double height) {
    motion::Skeleton s;
    s.names = {"hips", "head"};
    s.parents = {-1, 0};
    s.offsets = {Eigen::Vector3d::Zero(), Eigen::Vector3d(0.0, height, 0.0)};
    s.channels = {{}, {}};
    motion::index_channels(s);
    return s;
  };
  CHECK(guess_metres_per_unit(standing(1.7)) == 1.0);
  CHECK(guess_metres_per_unit(standing(170.0)) == 0.01);
  CHECK(guess_metres_per_unit(standing(1700.0)) == 0.001);
  CHECK(guess_metres_per_unit(standing(68.0)) == 0.0254);
  CHECK(guess_metres_per_unit(standing(27.0)) * 27.0 == Approx(1.75));  // no unit fits: 1.75 m tall
}

TEST_CASE("scene: the script is found in the source tree", "[cli][scene]") {
  const fs::path script = find_scene_script();
  CHECK(script.filename() == "cadence_scene.py");
  CHECK(fs::is_regular_file(script));
}
