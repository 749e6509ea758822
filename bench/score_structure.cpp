// Scores the section boundaries of audio/structure.h on corpus songs whose structure is known:
// tempo changes (manifest "tempo_kind": "change": the bar where the downbeat spacing changes) and the
// breakdowns listed below. A reference boundary is found when a found boundary lies within one bar of it;
// the found boundaries that are not within one bar of a reference are counted as extra. Files are split
// into two halves by the parity of the FNV-1a hash of their name (half 0 chooses parameters, both are
// reported). With --all, every file of the manifests is analysed and its boundary count printed.
//
//   score_structure MANIFEST_DIR... [--all] [--kernel-bars X] [--min-novelty X] [--min-section-bars X]
//                   [--repeat-tolerance X] [--weights CHROMA,TIMBRE,RHYTHM]
// Prints one row per file and the totals per half; exit code 0 (it is a report, not a test).
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "audio/analyze.h"
#include "audio/structure.h"
#include "core/error.h"

namespace fs = std::filesystem;

namespace {

// Breakdowns read from the songs' MIDI files: 0-based bar indices where the breakdown starts and ends
// (d2_techno_136_breakdown: bars 6-9 have no bass line and half the drums).
const std::map<std::string, std::vector<int>> kBreakdownBars = {{"d2_techno_136_breakdown", {6, 10}}};

int half_of(const std::string& name) {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (unsigned char c : name) {
    h ^= c;
    h *= 0x100000001b3ULL;
  }
  return static_cast<int>(h & 1U);
}

struct Reference {
  std::vector<double> boundaries_s;
  std::vector<double> bar_s;  // bar length at each boundary (the longer of the bars either side)
};

Reference reference_of(const nlohmann::json& entry) {
  Reference ref;
  const std::vector<double> down = entry.at("downbeats").get<std::vector<double>>();
  const std::string name = entry.at("name").get<std::string>();
  auto bar_at = [&](std::size_t i) {
    const double before = i > 0 ? down[i] - down[i - 1] : 0.0;
    const double after = i + 1 < down.size() ? down[i + 1] - down[i] : 0.0;
    return std::max(before, after);
  };
  if (entry.value("tempo_kind", "") == "change") {
    for (std::size_t i = 1; i + 1 < down.size(); ++i) {
      const double before = down[i] - down[i - 1], after = down[i + 1] - down[i];
      if (std::abs(after - before) > 0.03 * before) {
        ref.boundaries_s.push_back(down[i]);
        ref.bar_s.push_back(bar_at(i));
        break;
      }
    }
  }
  if (const auto it = kBreakdownBars.find(name); it != kBreakdownBars.end())
    for (int bar : it->second)
      if (static_cast<std::size_t>(bar) < down.size()) {
        ref.boundaries_s.push_back(down[static_cast<std::size_t>(bar)]);
        ref.bar_s.push_back(bar_at(static_cast<std::size_t>(bar)));
      }
  return ref;
}

fs::path audio_path(const fs::path& dir, const std::string& name) {
  for (const char* ext : {".flac", ".wav"})
    if (fs::exists(dir / (name + ext))) return dir / (name + ext);
  return {};
}

struct Totals {
  int refs = 0, hits = 0, found = 0, extra = 0, files = 0;
};

}  // namespace

int main(int argc, char** argv) {
  std::vector<fs::path> dirs;
  bool all = false;
  cadence::audio::StructureOptions options;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() { return i + 1 < argc ? std::stod(argv[++i]) : 0.0; };
    if (a == "--all") all = true;
    else if (a == "--kernel-bars") options.kernel_bars = value();
    else if (a == "--min-novelty") options.min_novelty = value();
    else if (a == "--min-section-bars") options.min_section_bars = value();
    else if (a == "--repeat-tolerance") options.repeat_tolerance = value();
    else if (a == "--weights" && i + 1 < argc) {
      if (std::sscanf(argv[++i], "%lf,%lf,%lf", &options.chroma_weight, &options.timbre_weight, &options.rhythm_weight) != 3) {
        std::cerr << "--weights expects CHROMA,TIMBRE,RHYTHM\n";
        return 1;
      }
    } else dirs.emplace_back(a);
  }
  if (dirs.empty()) {
    std::cerr << "usage: score_structure MANIFEST_DIR... [--all] [--kernel-bars X] [--min-novelty X] "
                 "[--min-section-bars X] [--repeat-tolerance X] [--weights C,T,R]\n";
    return 1;
  }
  try {
    cadence::audio::validate_structure_options(options);
    Totals totals[2];
    for (const fs::path& dir : dirs) {
      std::ifstream in(dir / "manifest.json");
      if (!in) throw cadence::IoError((dir / "manifest.json").string() + ": cannot open");
      const nlohmann::json manifest = nlohmann::json::parse(in);
      for (const auto& entry : manifest) {
        const std::string name = entry.at("name").get<std::string>();
        const Reference ref = reference_of(entry);
        if (ref.boundaries_s.empty() && !all) continue;
        const fs::path path = audio_path(dir, name);
        if (path.empty()) continue;
        const auto analysis = cadence::audio::analyze_music(path);
        const auto structure = cadence::audio::analyze_structure_file(path, analysis, options);
        const int half = half_of(name);
        int hits = 0, extra = 0;
        for (std::size_t r = 0; r < ref.boundaries_s.size(); ++r)
          for (double b : structure.boundary_times_s)
            if (std::abs(b - ref.boundaries_s[r]) <= ref.bar_s[r] + 1e-6) {
              ++hits;
              break;
            }
        for (double b : structure.boundary_times_s) {
          bool near = false;
          for (std::size_t r = 0; r < ref.boundaries_s.size(); ++r) near = near || std::abs(b - ref.boundaries_s[r]) <= ref.bar_s[r] + 1e-6;
          extra += near ? 0 : 1;
        }
        std::printf("%-28s half %d  ref", name.c_str(), half);
        for (double b : ref.boundaries_s) std::printf(" %.2f", b);
        std::printf("  found");
        for (double b : structure.boundary_times_s) std::printf(" %.2f", b);
        std::printf("  labels ");
        for (const auto& sec : structure.sections) std::printf("%c", static_cast<char>('A' + std::min(sec.label, 25)));
        std::printf("  hits %d/%zu extra %d\n", hits, ref.boundaries_s.size(), extra);
        Totals& t = totals[half];
        t.refs += static_cast<int>(ref.boundaries_s.size());
        t.hits += hits;
        t.found += static_cast<int>(structure.boundary_times_s.size());
        t.extra += ref.boundaries_s.empty() ? 0 : extra;
        t.files += 1;
      }
    }
    for (int h = 0; h < 2; ++h)
      std::printf("half %d: %d files, %d of %d reference boundaries found within one bar, %d extra boundaries on "
                  "files with a reference, %d boundaries in all\n",
                  h, totals[h].files, totals[h].hits, totals[h].refs, totals[h].extra, totals[h].found);
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
