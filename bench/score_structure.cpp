// Scores the section boundaries of audio/structure.h on corpus songs whose structure is known:
// tempo changes (manifest "tempo_kind": "change": the bar where the downbeat spacing changes) and the
// breakdowns listed below. A reference boundary is found when a found boundary lies within one bar of it;
// the found boundaries that are not within one bar of a reference are counted as extra. Files are split
// into two halves by the parity of the FNV-1a hash of their name (half 0 chooses parameters, both are
// reported). With --all, every file of the manifests is analysed and its boundary count printed.
// With --built, songs are built from known parts instead: for each pair of neighbouring steady 4/4
// songs (manifest order, same sample rate) A B A B of 4 bars each, cut at the manifest's downbeats (A is
// bars 1-4 and then 5-8 of the first song, B likewise of the second: the same material, other audio),
// concatenated and analysed as one song (beats tracked by analyze_samples); a boundary is found within
// one bar of a part start, and the repeats are recognised when the sections are labelled A B A B.
//
//   score_structure MANIFEST_DIR... [--all | --built] [--kernel-bars X] [--min-novelty X] [--min-section-bars X]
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
#include "audio/audio_file.h"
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
  int refs = 0, hits = 0, found = 0, extra = 0, files = 0, repeats = 0;
};

// The samples of bars [first_bar, first_bar + bars) of a song (downbeats from its manifest entry).
std::vector<float> cut_bars(const cadence::audio::MonoAudio& audio, const std::vector<double>& down, int first_bar, int bars) {
  const double a = down[static_cast<std::size_t>(first_bar)], b = down[static_cast<std::size_t>(first_bar + bars)];
  const auto i0 = static_cast<std::size_t>(a * audio.sample_rate_hz), i1 = static_cast<std::size_t>(b * audio.sample_rate_hz);
  return {audio.samples.begin() + static_cast<std::ptrdiff_t>(i0), audio.samples.begin() + static_cast<std::ptrdiff_t>(std::min(i1, audio.samples.size()))};
}

void score_built(const std::vector<fs::path>& dirs, const cadence::audio::StructureOptions& options) {
  Totals totals[2];
  for (const fs::path& dir : dirs) {
    std::ifstream in(dir / "manifest.json");
    if (!in) throw cadence::IoError((dir / "manifest.json").string() + ": cannot open");
    const nlohmann::json manifest = nlohmann::json::parse(in);
    std::vector<nlohmann::json> steady;
    for (const auto& e : manifest)
      if (e.value("tempo_kind", "") == "steady" && e.value("meter", 0) == 4 && e.at("downbeats").size() >= 10 &&
          !audio_path(dir, e.at("name").get<std::string>()).empty())
        steady.push_back(e);
    for (std::size_t i = 0; i + 1 < steady.size(); i += 2) {
      const nlohmann::json& ea = steady[i];
      const nlohmann::json& eb = steady[i + 1];
      const auto a = cadence::audio::read_audio_mono(audio_path(dir, ea.at("name").get<std::string>()));
      const auto b = cadence::audio::read_audio_mono(audio_path(dir, eb.at("name").get<std::string>()));
      if (a.sample_rate_hz != b.sample_rate_hz) continue;
      const std::vector<double> da = ea.at("downbeats").get<std::vector<double>>(), db = eb.at("downbeats").get<std::vector<double>>();
      const std::vector<std::vector<float>> parts = {cut_bars(a, da, 1, 4), cut_bars(b, db, 1, 4), cut_bars(a, da, 5, 4),
                                                     cut_bars(b, db, 5, 4)};
      const double bars_s[] = {da[5] - da[1], db[5] - db[1]};
      std::vector<float> song;
      std::vector<double> starts_s;
      for (const auto& p : parts) {
        starts_s.push_back(static_cast<double>(song.size()) / a.sample_rate_hz);
        song.insert(song.end(), p.begin(), p.end());
      }
      const std::string name = ea.at("name").get<std::string>() + "+" + eb.at("name").get<std::string>();
      const auto analysis = cadence::audio::analyze_samples(song, a.sample_rate_hz, {}, name);
      const auto structure = cadence::audio::analyze_structure(song, a.sample_rate_hz, analysis, options);
      int hits = 0;
      for (std::size_t r = 1; r < starts_s.size(); ++r)
        for (double t : structure.boundary_times_s)
          if (std::abs(t - starts_s[r]) <= bars_s[r % 2] / 4.0 + 1e-6) {
            ++hits;
            break;
          }
      const auto& sec = structure.sections;
      const bool abab = sec.size() == 4 && sec[0].label == sec[2].label && sec[1].label == sec[3].label && sec[0].label != sec[1].label;
      const int half = half_of(name);
      std::printf("%-44s half %d  parts", name.c_str(), half);
      for (std::size_t r = 1; r < starts_s.size(); ++r) std::printf(" %.2f", starts_s[r]);
      std::printf("  found");
      for (double t : structure.boundary_times_s) std::printf(" %.2f", t);
      std::printf("  labels ");
      for (const auto& x : sec) std::printf("%c", static_cast<char>('A' + std::min(x.label, 25)));
      std::printf("  hits %d/3%s\n", hits, abab ? "  repeats recognised" : "");
      Totals& t = totals[half];
      t.refs += 3;
      t.hits += hits;
      t.found += static_cast<int>(structure.boundary_times_s.size());
      t.files += 1;
      t.repeats += abab ? 1 : 0;
    }
  }
  for (int h = 0; h < 2; ++h)
    std::printf("half %d: %d built songs, %d of %d part boundaries found within one bar, %d boundaries in all, "
                "A B A B recognised in %d\n",
                h, totals[h].files, totals[h].hits, totals[h].refs, totals[h].found, totals[h].repeats);
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<fs::path> dirs;
  bool all = false, built = false;
  cadence::audio::StructureOptions options;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() { return i + 1 < argc ? std::stod(argv[++i]) : 0.0; };
    if (a == "--all") all = true;
    else if (a == "--built") built = true;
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
    if (built) {
      score_built(dirs, options);
      return 0;
    }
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
