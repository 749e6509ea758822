// Scores the beat tracker on a corpus directory of NAME.wav + NAME.beats (+ NAME.tempo): beat F-measure
// (+-70 ms, beats in the first 5 s ignored, the mir_eval convention), tempo within 4 % (Acc1) and within
// 4 % of x2, x1/2, x3, x1/3 (Acc2), mean signed offset of matched beats. Optionally scores another
// tracker's output: --other DIR holds NAME.txt files with one beat time per line (e.g. aubiotrack's).
//
//   score_beats CORPUS_DIR [--other DIR --other-name NAME] [--tempo-hint BPM]
// Prints one row per file and the means; exit code 0 (it is a report, not a test).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "audio/analyze.h"
#include "core/beat_metrics.h"
#include "core/error.h"

namespace fs = std::filesystem;

namespace {

std::vector<double> read_times(const fs::path& path) {
  std::vector<double> out;
  std::ifstream in(path);
  double t;
  while (in >> t) {
    out.push_back(t);
    // aubiotrack and similar tools may print extra columns; keep the first number of each line.
    in.ignore(1 << 20, '\n');
  }
  return out;
}

double read_number(const fs::path& path) {
  std::ifstream in(path);
  double x = 0.0;
  in >> x;
  return x;
}

bool tempo_ok(double est, double ref, double tol = 0.04) { return ref > 0 && std::abs(est - ref) <= tol * ref; }

double mean_offset(const std::vector<double>& ref, const std::vector<double>& est) {
  double sum = 0.0;
  int n = 0;
  for (double d : cadence::nearest_offsets_s(ref, est))
    if (std::abs(d) <= 0.070) {
      sum += d;
      ++n;
    }
  return n ? sum / n : 0.0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::cerr << "usage: score_beats CORPUS_DIR [--other DIR] [--other-name NAME] [--tempo-hint BPM]\n";
    return 2;
  }
  const fs::path dir = argv[1];
  fs::path other;
  std::string other_name = "other";
  cadence::audio::AnalyzeOptions options;
  for (int i = 2; i + 1 < argc; i += 2) {
    const std::string key = argv[i];
    if (key == "--other") other = argv[i + 1];
    else if (key == "--other-name") other_name = argv[i + 1];
    else if (key == "--tempo-hint") options.beats.tempo.tempo_hint_bpm = std::stod(argv[i + 1]);
  }
  // Optional: manifest.json with per-file "downbeats" (bar starts, s) and "meter".
  nlohmann::json manifest;
  if (std::ifstream m(dir / "manifest.json"); m) manifest = nlohmann::json::parse(m, nullptr, false);
  auto reference_downbeats = [&](const std::string& name, int& meter) {
    std::vector<double> out;
    if (!manifest.is_array()) return out;
    for (const auto& e : manifest)
      if (e.value("name", "") == name) {
        meter = e.value("meter", 0);
        if (e.contains("downbeats")) out = e["downbeats"].get<std::vector<double>>();
      }
    return out;
  };
  double sum_down_f = 0.0;
  int meter_ok = 0, down_files = 0;
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ".wav" && fs::exists(fs::path(e.path()).replace_extension(".beats")))
      files.push_back(e.path());
  std::sort(files.begin(), files.end());

  std::printf("%-28s %7s %7s %6s %5s %5s %8s %4s %6s", "file", "refBPM", "estBPM", "F", "acc1", "acc2", "off_ms", "bpb", "downF");
  if (!other.empty()) std::printf(" | %-6s %6s %7s", other_name.c_str(), "F", "BPM");
  std::printf("\n");
  double sum_f = 0.0, sum_other_f = 0.0;
  int acc1 = 0, acc2 = 0, other_acc1 = 0;
  for (const fs::path& wav : files) {
    const std::string name = wav.stem().string();
    const std::vector<double> ref = read_times(fs::path(wav).replace_extension(".beats"));
    const double ref_bpm = read_number(fs::path(wav).replace_extension(".tempo"));
    cadence::audio::MusicAnalysis a;
    try {
      a = cadence::audio::analyze_music(wav, options);
    } catch (const cadence::Error& e) {
      std::printf("%-28s error: %s\n", name.c_str(), e.what());
      continue;
    }
    const auto ref5 = cadence::trim_beats(ref, 5.0);
    const auto est5 = cadence::trim_beats(a.beat_times_s, 5.0);
    const double f = cadence::beat_f_measure(ref5, est5, 0.070);
    const bool ok1 = tempo_ok(a.tempo_bpm, ref_bpm);
    bool ok2 = false;
    for (double m : {1.0, 2.0, 0.5, 3.0, 1.0 / 3.0}) ok2 = ok2 || tempo_ok(a.tempo_bpm, ref_bpm * m);
    sum_f += f;
    acc1 += ok1;
    acc2 += ok2;
    int meter = 0;
    const auto ref_down = cadence::trim_beats(reference_downbeats(name, meter), 5.0);
    double down_f = -1.0;
    if (!ref_down.empty()) {
      down_f = cadence::beat_f_measure(ref_down, cadence::trim_beats(a.downbeat_times_s, 5.0), 0.070);
      sum_down_f += down_f;
      meter_ok += a.beats_per_bar == meter;
      ++down_files;
    }
    std::printf("%-28s %7.2f %7.2f %6.3f %5s %5s %8.1f %4d %6.3f", name.c_str(), ref_bpm, a.tempo_bpm, f, ok1 ? "yes" : "no",
                ok2 ? "yes" : "no", 1000.0 * mean_offset(ref5, est5), a.beats_per_bar, down_f);
    if (!other.empty()) {
      const std::vector<double> est = read_times(other / (name + ".txt"));
      const double fo = cadence::beat_f_measure(ref5, cadence::trim_beats(est, 5.0), 0.070);
      double bpm_o = 0.0;
      if (est.size() >= 2) bpm_o = cadence::audio::tempo_from_beats(est);
      sum_other_f += fo;
      other_acc1 += tempo_ok(bpm_o, ref_bpm);
      std::printf(" | %-6s %6.3f %7.2f", "", fo, bpm_o);
    }
    std::printf("\n");
  }
  const double n = static_cast<double>(files.size());
  std::printf("mean F %.3f, tempo Acc1 %d/%zu, Acc2 %d/%zu", n ? sum_f / n : 0.0, acc1, files.size(), acc2, files.size());
  if (!other.empty()) std::printf(" | %s: mean F %.3f, tempo Acc1 %d/%zu", other_name.c_str(), n ? sum_other_f / n : 0.0, other_acc1, files.size());
  std::printf("\n");
  if (down_files > 0)
    std::printf("downbeats: mean F %.3f (+-70 ms, after 5 s), meter right on %d/%d\n", sum_down_f / down_files, meter_ok, down_files);
  return 0;
}
