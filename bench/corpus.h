// Corpus helpers shared by the bench programs that read an annotated audio corpus (score_beats,
// learn_rhythm_patterns): NAME.{wav,flac} with NAME.beats (one time per line) beside it, and the
// tune / test split of docs/music-analysis.md by the parity of the FNV-1a 32-bit hash of the base name.
#pragma once

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace cadence::bench {

// The first number of each line (aubiotrack and similar tools may print extra columns).
inline std::vector<double> read_times(const std::filesystem::path& path) {
  std::vector<double> out;
  std::ifstream in(path);
  double t;
  while (in >> t) {
    out.push_back(t);
    in.ignore(1 << 20, '\n');
  }
  return out;
}

inline std::uint32_t fnv1a(const std::string& s) {
  std::uint32_t h = 2166136261u;
  for (unsigned char c : s) {
    h ^= c;
    h *= 16777619u;
  }
  return h;
}

// The audio files with a .beats file beside them, in the chosen half ("all", "tune": even hash, "test":
// odd hash), sorted.
inline std::vector<std::filesystem::path> corpus_files(const std::filesystem::path& dir, const std::string& split) {
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    const auto ext = e.path().extension();
    if ((ext != ".wav" && ext != ".flac") || !std::filesystem::exists(std::filesystem::path(e.path()).replace_extension(".beats")))
      continue;
    const bool even = fnv1a(e.path().stem().string()) % 2 == 0;
    if ((split == "tune" && !even) || (split == "test" && even)) continue;
    files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

}  // namespace cadence::bench
