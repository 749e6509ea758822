// Helpers shared by the test executables: where the repository's fixtures and ../shared live, and
// scratch directories.
#pragma once

#include <filesystem>
#include <optional>
#include <random>
#include <string>

namespace cadence::test {

inline std::filesystem::path source_dir() { return CADENCE_SOURCE_DIR; }
inline std::filesystem::path fixture(const std::string& name) { return source_dir() / "tests" / "data" / name; }

// ../shared beside the repository, or nullopt when it is absent (tests then WARN and return).
inline std::optional<std::filesystem::path> shared_dir() {
  std::filesystem::path dir = CADENCE_SHARED_DIR;
  if (std::filesystem::is_directory(dir / "data")) return std::filesystem::weakly_canonical(dir);
  return std::nullopt;
}

// A fresh empty directory under the system temp dir, removed when the object goes away.
struct TempDir {
  std::filesystem::path path;
  TempDir() {
    std::random_device rd;
    path = std::filesystem::temp_directory_path() / ("cadence-test-" + std::to_string(rd()) + std::to_string(rd()));
    std::filesystem::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  std::filesystem::path operator/(const std::string& name) const { return path / name; }
};

}  // namespace cadence::test

// Skip the rest of a test case with a visible message when ../shared is absent.
#define CADENCE_REQUIRE_SHARED(var)                                                   \
  const auto var##_opt = ::cadence::test::shared_dir();                               \
  if (!var##_opt) {                                                                   \
    WARN("skipped: ../shared (beside the repository) is absent; this test needs it"); \
    return;                                                                           \
  }                                                                                   \
  const std::filesystem::path var = *var##_opt
