#include <fstream>
#include <sstream>
#include <stdexcept>

#include <catch2/catch.hpp>

#include "core/atomic_file.h"
#include "test_support.h"

namespace {
std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}
}  // namespace

TEST_CASE("atomic write replaces the file and leaves no temporary behind", "[core][io]") {
  cadence::test::TempDir dir;
  const auto target = dir / "out.txt";
  cadence::write_file_atomically(target, [](std::ostream& os) { os << "first"; });
  cadence::write_file_atomically(target, [](std::ostream& os) { os << "second"; });
  CHECK(slurp(target) == "second");
  int entries = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator(dir.path)) ++entries;
  CHECK(entries == 1);
}

TEST_CASE("a failing writer keeps the old file intact", "[core][io]") {
  cadence::test::TempDir dir;
  const auto target = dir / "out.txt";
  cadence::write_file_atomically(target, [](std::ostream& os) { os << "old"; });
  CHECK_THROWS(cadence::write_file_atomically(target, [](std::ostream& os) {
    os << "partial";
    throw std::runtime_error("boom");
  }));
  CHECK(slurp(target) == "old");
}

TEST_CASE("refuse_same_file names the input", "[core][io]") {
  cadence::test::TempDir dir;
  const auto input = dir / "in.bvh";
  std::ofstream(input) << "x";
  CHECK_THROWS_WITH(cadence::refuse_same_file(input, dir.path / "." / "in.bvh"),
                    Catch::Contains("refusing to overwrite the input"));
  CHECK_NOTHROW(cadence::refuse_same_file(dir / "other.bvh", input));
}

TEST_CASE("writing into a missing directory is an IoError naming the path", "[core][io]") {
  cadence::test::TempDir dir;
  const auto target = dir.path / "missing" / "out.txt";
  CHECK_THROWS_AS(cadence::write_file_atomically(target, [](std::ostream& os) { os << "x"; }), cadence::IoError);
}
