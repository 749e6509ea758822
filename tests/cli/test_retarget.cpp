// `cadence retarget`: bad input throws the documented errors and writes nothing.
#include <catch2/catch.hpp>

#include <filesystem>

#include "cli/cmd_retarget.h"
#include "core/error.h"
#include "test_support.h"

using namespace cadence;
using Catch::Contains;

TEST_CASE("retarget writes the output, and nothing on bad input", "[cli][retarget]") {
  test::TempDir dir;
  cli::RetargetOptions o;
  o.input = (test::source_dir() / "examples" / "db" / "02_01.bvh").string();
  o.rig = (test::source_dir() / "examples" / "db" / "cmu_60_01.bvh").string();
  o.output = (dir / "out.bvh").string();
  CHECK(cli::run_retarget(o) == cli::kExitOk);
  CHECK(std::filesystem::file_size(o.output) > 1000);

  o.output = (dir / "bad.bvh").string();
  cli::RetargetOptions unmappable = o;
  unmappable.rig = test::fixture("two_joint.bvh").string();
  REQUIRE_THROWS_WITH(cli::run_retarget(unmappable), Contains("two_joint.bvh:2: cannot retarget"));
  cli::RetargetOptions unknown = o;
  unknown.joint_map = test::fixture("joint_map_unknown.txt").string();
  REQUIRE_THROWS_AS(cli::run_retarget(unknown), ParseError);
  cli::RetargetOptions duplicate = o;
  duplicate.joint_map = test::fixture("joint_map_duplicate.txt").string();
  REQUIRE_THROWS_WITH(cli::run_retarget(duplicate), Contains("joint_map_duplicate.txt:3:"));
  CHECK_FALSE(std::filesystem::exists(o.output));
  // Never over an input.
  cli::RetargetOptions onto_input = o;
  onto_input.output = o.rig;
  REQUIRE_THROWS_AS(cli::run_retarget(onto_input), IoError);
}
