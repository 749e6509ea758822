// Learns the bar patterns of the rhythm-pattern phase decision (audio/rhythm_pattern.h) from annotated
// beats and bar starts, and writes them as the generated header audio/rhythm_patterns_data.h.
//
// For each file of the split: the onset envelope (analyze_music, the phase decision off), the grid
// features (rhythm_grid) along the annotated beats (NAME.beats), and one bar per annotated bar start
// (manifest.json "downbeats" and "meter"; without them, the bars of estimate_downbeats on the annotated
// beats). Per meter, k-means (k-means++ seeding, fixed seed) over the bar vectors gives the patterns; each
// pattern's per-position variance is shrunk towards the meter's pooled variance (--prior-bars pseudo-bars),
// as clusters of a few bars would otherwise get near-zero variances.
//
// --loo also reports, for every file, the phase margin (PhaseScore::margin) of the tracked beats and of
// the annotated beats under patterns learned from the other files only (leave one file out), and whether
// the tracker's beats are on the annotated beats or on their midpoints ("on" / "off": at least 80 % of the
// tracked beats within 70 ms of them, at the annotated tempo within 4 %; "-" otherwise): the honest way to choose
// kRhythmPhaseMargin on the same half the patterns are learned from.
//
//   learn_rhythm_patterns CORPUS_DIR [--split all|tune|test] [--clusters4 K] [--clusters3 K]
//                         [--restarts N] [--prior-bars N] [--out FILE] [--date YYYY-MM-DD] [--loo]
// (learn_rhythm_patterns --help lists them.) The header is a function of the corpus, the options and the
// stated date, so the same command with --date of the committed header reproduces it byte for byte.
// Exit code 0 on success, 1 on bad input (an error naming the file), 2 on bad usage.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "audio/analyze.h"
#include "audio/beats.h"
#include "audio/rhythm_pattern.h"
#include "bench/corpus.h"
#include "core/atomic_file.h"
#include "core/beat_metrics.h"
#include "core/error.h"

namespace fs = std::filesystem;
using cadence::audio::kPatternBands;
using cadence::audio::RhythmGrid;
using cadence::audio::RhythmPattern;

namespace {

constexpr double kPriorBars = 5.0;  // default of --prior-bars
constexpr double kMinVariance = 1e-3;
constexpr int kIterations = 50;

struct FileData {
  std::string name;
  int meter = 0;
  std::vector<std::vector<double>> bars;  // each positions x kPatternBands
  RhythmGrid tracked, annotated;
  std::string tracked_phase;              // "on", "off" or "-" (neither: other tempo or phase)
};

double sq_distance(const std::vector<double>& a, const std::vector<double>& b) {
  double d = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) d += (a[i] - b[i]) * (a[i] - b[i]);
  return d;
}

// Mean of the rows of x labelled c and how many there are (the mean is zeros without any).
struct ClusterMean {
  std::vector<double> mean;
  double count = 0.0;
};
ClusterMean cluster_mean(const std::vector<std::vector<double>>& x, const std::vector<int>& label, int c) {
  ClusterMean out{std::vector<double>(x[0].size(), 0.0), 0.0};
  for (std::size_t i = 0; i < x.size(); ++i)
    if (label[i] == c) {
      for (std::size_t j = 0; j < out.mean.size(); ++j) out.mean[j] += x[i][j];
      out.count += 1.0;
    }
  if (out.count > 0.0)
    for (double& m : out.mean) m /= out.count;
  return out;
}

// k-means with k-means++ seeding (Arthur & Vassilvitskii 2007), fixed seed; returns each bar's cluster.
std::vector<int> kmeans_once(const std::vector<std::vector<double>>& x, int k, unsigned seed) {
  std::mt19937 rng(seed);
  std::vector<std::vector<double>> centres{x[std::uniform_int_distribution<std::size_t>(0, x.size() - 1)(rng)]};
  while (static_cast<int>(centres.size()) < k) {
    std::vector<double> d(x.size());
    for (std::size_t i = 0; i < x.size(); ++i) {
      d[i] = std::numeric_limits<double>::infinity();
      for (const auto& c : centres) d[i] = std::min(d[i], sq_distance(x[i], c));
    }
    centres.push_back(x[std::discrete_distribution<std::size_t>(d.begin(), d.end())(rng)]);
  }
  std::vector<int> label(x.size(), 0);
  for (int it = 0; it < kIterations; ++it) {
    for (std::size_t i = 0; i < x.size(); ++i) {
      double best = std::numeric_limits<double>::infinity();
      for (int c = 0; c < k; ++c)
        if (const double d = sq_distance(x[i], centres[static_cast<std::size_t>(c)]); d < best) {
          best = d;
          label[i] = c;
        }
    }
    for (int c = 0; c < k; ++c)
      if (ClusterMean m = cluster_mean(x, label, c); m.count > 0.0) centres[static_cast<std::size_t>(c)] = std::move(m.mean);
  }
  return label;
}

// The best (least within-cluster squared distance) of restarts runs with seeds 1, 2, ...
std::vector<int> kmeans(const std::vector<std::vector<double>>& x, int k, int restarts) {
  std::vector<int> best;
  double best_cost = std::numeric_limits<double>::infinity();
  for (int r = 1; r <= restarts; ++r) {
    std::vector<int> label = kmeans_once(x, k, static_cast<unsigned>(r));
    double cost = 0.0;
    for (int c = 0; c < k; ++c) {
      const ClusterMean m = cluster_mean(x, label, c);
      for (std::size_t i = 0; i < x.size(); ++i)
        if (label[i] == c) cost += sq_distance(x[i], m.mean);
    }
    if (cost < best_cost) {
      best_cost = cost;
      best = std::move(label);
    }
  }
  return best;
}

struct LearnOptions {
  int clusters4 = 4;
  int clusters3 = 2;
  int restarts = 10;
  double prior_bars = kPriorBars;
};

// Patterns of one meter from its bars.
std::vector<RhythmPattern> learn(const std::vector<std::vector<double>>& bars, int meter, int clusters, double total_bars,
                                 const LearnOptions& o) {
  std::vector<RhythmPattern> out;
  if (bars.size() < 2) return out;
  const std::size_t dims = bars[0].size();
  std::vector<double> pooled_mean(dims, 0.0), pooled_var(dims, 0.0);
  for (const auto& b : bars)
    for (std::size_t j = 0; j < dims; ++j) pooled_mean[j] += b[j] / static_cast<double>(bars.size());
  for (const auto& b : bars)
    for (std::size_t j = 0; j < dims; ++j) pooled_var[j] += (b[j] - pooled_mean[j]) * (b[j] - pooled_mean[j]) / static_cast<double>(bars.size());
  const int k = std::max(1, std::min(clusters, static_cast<int>(bars.size()) / 10));
  const std::vector<int> label = kmeans(bars, k, o.restarts);
  for (int c = 0; c < k; ++c) {
    ClusterMean m = cluster_mean(bars, label, c);
    const double n = m.count;
    if (n == 0.0) continue;
    RhythmPattern p;
    p.beats_per_bar = meter;
    p.mean = std::move(m.mean);
    p.variance.assign(dims, 0.0);
    for (std::size_t i = 0; i < bars.size(); ++i)
      if (label[i] == c)
        for (std::size_t j = 0; j < dims; ++j) p.variance[j] += (bars[i][j] - p.mean[j]) * (bars[i][j] - p.mean[j]);
    for (std::size_t j = 0; j < dims; ++j)
      p.variance[j] = std::max(kMinVariance, (p.variance[j] + o.prior_bars * pooled_var[j]) / (n + o.prior_bars));
    p.weight = n / total_bars;
    out.push_back(std::move(p));
  }
  return out;
}

std::vector<RhythmPattern> learn_all(const std::vector<FileData>& files, const LearnOptions& o, const std::string& skip) {
  std::vector<std::vector<double>> bars4, bars3;
  for (const FileData& f : files)
    if (f.name != skip)
      for (const auto& b : f.bars) (f.meter == 3 ? bars3 : bars4).push_back(b);
  const double total = static_cast<double>(bars4.size() + bars3.size());
  std::vector<RhythmPattern> out = learn(bars4, 4, o.clusters4, total, o);
  for (RhythmPattern& p : learn(bars3, 3, o.clusters3, total, o)) out.push_back(std::move(p));
  return out;
}

// Share of est beats (after 5 s) within 70 ms of one of ref.
double share_near(const std::vector<double>& ref, const std::vector<double>& est) {
  const auto e = cadence::trim_beats(est, 5.0);
  if (e.empty() || ref.empty()) return 0.0;
  int n = 0;
  for (double d : cadence::nearest_offsets_s(ref, e)) n += std::abs(d) <= 0.070;
  return static_cast<double>(n) / static_cast<double>(e.size());
}

FileData read_file_data(const fs::path& file, const nlohmann::json& manifest) {
  FileData f;
  f.name = file.stem().string();
  const std::vector<double> ref = cadence::bench::read_times(fs::path(file).replace_extension(".beats"));
  if (ref.size() < 8) throw cadence::IoError(fs::path(file).replace_extension(".beats").string() + ": fewer than 8 beats");
  cadence::audio::AnalyzeOptions options;
  options.beats.rhythm_phase = false;
  const cadence::audio::MusicAnalysis a = cadence::audio::analyze_music(file, options);
  std::vector<double> downbeats;
  if (manifest.is_array())
    for (const auto& e : manifest)
      if (e.value("name", "") == f.name) {
        f.meter = e.value("meter", 0);
        if (e.contains("downbeats")) downbeats = e["downbeats"].get<std::vector<double>>();
      }
  if (downbeats.empty() || (f.meter != 3 && f.meter != 4)) {
    const cadence::audio::Downbeats d = cadence::audio::estimate_downbeats(a.envelope, ref);
    downbeats = d.downbeat_times_s;
    f.meter = d.beats_per_bar;
  }
  f.annotated = cadence::audio::rhythm_grid(a.envelope, ref);
  f.tracked = cadence::audio::rhythm_grid(a.envelope, a.beat_times_s);
  const auto bar = static_cast<std::size_t>(f.meter * cadence::audio::kGridPerBeat);
  for (std::size_t i = 0; i < ref.size() && f.meter > 0; ++i) {
    bool down = false;
    for (double d : downbeats) down = down || std::abs(d - ref[i]) < 0.035;
    const std::size_t start = i * cadence::audio::kGridPerBeat;
    if (!down || start + bar > f.annotated.positions()) continue;
    f.bars.emplace_back(f.annotated.values.begin() + static_cast<std::ptrdiff_t>(start * kPatternBands),
                        f.annotated.values.begin() + static_cast<std::ptrdiff_t>((start + bar) * kPatternBands));
  }
  std::vector<double> mid;
  for (std::size_t i = 0; i + 1 < ref.size(); ++i) mid.push_back(0.5 * (ref[i] + ref[i + 1]));
  const double on = share_near(ref, a.beat_times_s), off = share_near(mid, a.beat_times_s);
  const double ref_bpm = cadence::audio::tempo_from_beats(ref), tracked_bpm = cadence::audio::tempo_from_beats(a.beat_times_s);
  const bool same_tempo = std::abs(tracked_bpm - ref_bpm) <= 0.04 * ref_bpm;
  f.tracked_phase = !same_tempo ? "-" : on >= 0.8 ? "on" : off >= 0.8 ? "off" : "-";
  return f;
}

void write_header(const fs::path& out, const std::vector<RhythmPattern>& patterns, const std::string& provenance) {
  cadence::write_file_atomically(out, [&](std::ostream& os) {
    os << "// Generated by bench/learn_rhythm_patterns: do not edit; regenerate with the command below.\n"
       << provenance << "#pragma once\n\n#include <array>\n\nnamespace cadence::audio::generated {\n\n"
       << "struct RhythmPatternData {\n  int beats_per_bar;\n  double weight;\n"
       << "  std::array<double, " << cadence::audio::kMaxPatternPositions * kPatternBands << "> mean;      // positions x bands, row-major; zero-padded\n"
       << "  std::array<double, " << cadence::audio::kMaxPatternPositions * kPatternBands << "> variance;\n};\n\n"
       << "inline constexpr std::array<RhythmPatternData, " << patterns.size() << "> kRhythmPatterns{{\n";
    os << std::setprecision(5);
    for (const RhythmPattern& p : patterns) {
      const auto row = [&os](const std::vector<double>& v, double pad) {
        os << "{";
        for (int j = 0; j < cadence::audio::kMaxPatternPositions * kPatternBands; ++j)
          os << (j ? ", " : "") << (j < static_cast<int>(v.size()) ? v[static_cast<std::size_t>(j)] : pad);
        os << "}";
      };
      os << "    {" << p.beats_per_bar << ", " << p.weight << ",\n     ";
      row(p.mean, 0.0);
      os << ",\n     ";
      row(p.variance, 1.0);
      os << "},\n";
    }
    os << "}};\n\n}  // namespace cadence::audio::generated\n";
  });
}

}  // namespace

int main(int argc, char** argv) {
  fs::path dir, out;
  std::string split = "tune", date;
  LearnOptions lo;
  bool loo = false;
  CLI::App app{"Learns the bar patterns of the rhythm-pattern phase decision from annotated beats and bar starts."};
  app.add_option("corpus", dir, "directory of NAME.{wav,flac} + NAME.beats (+ manifest.json)")->required()->check(CLI::ExistingDirectory);
  app.add_option("--split", split, "which half: all, tune (even name hash), test (odd)")
      ->capture_default_str()->check(CLI::IsMember({"all", "tune", "test"}));
  app.add_option("--clusters4", lo.clusters4, "patterns of 4/4")->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--clusters3", lo.clusters3, "patterns of 3/4")->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--restarts", lo.restarts, "k-means restarts (fixed seeds)")->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--prior-bars", lo.prior_bars, "pseudo-bars of the pooled variance")->capture_default_str()->check(CLI::NonNegativeNumber);
  app.add_option("--out", out, "write the generated header here (atomically)");
  app.add_option("--date", date, "the date the header states, YYYY-MM-DD (default: today, UTC); "
                                 "the header is otherwise a function of the corpus and the options");
  app.add_flag("--loo", loo, "report the leave-one-file-out phase margins");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  try {
    nlohmann::json manifest;
    if (std::ifstream m(dir / "manifest.json"); m) manifest = nlohmann::json::parse(m, nullptr, false);
    std::vector<FileData> files;
    std::size_t bars = 0;
    for (const fs::path& file : cadence::bench::corpus_files(dir, split)) {
      files.push_back(read_file_data(file, manifest));
      bars += files.back().bars.size();
    }
    std::printf("%zu files, %zu bars (split %s)\n", files.size(), bars, split.c_str());
    if (loo) {
      const std::vector<RhythmPattern> all = learn_all(files, lo, "");
      std::printf("%-36s %5s %7s %9s %6s %9s %9s %6s\n", "file", "meter", "tracked", "loo", "share", "annotated", "in-sample", "share");
      for (const FileData& f : files) {
        const std::vector<RhythmPattern> p = learn_all(files, lo, f.name);
        const auto loo_score = cadence::audio::score_phase(f.tracked, p), in_score = cadence::audio::score_phase(f.tracked, all);
        std::printf("%-36s %5d %7s %9.3f %6.2f %9.3f %9.3f %6.2f\n", f.name.c_str(), f.meter, f.tracked_phase.c_str(),
                    loo_score.margin(), loo_score.off_bar_share, cadence::audio::score_phase(f.annotated, p).margin(),
                    in_score.margin(), in_score.off_bar_share);
      }
    }
    if (!out.empty()) {
      const std::vector<RhythmPattern> patterns = learn_all(files, lo, "");
      if (date.empty()) {
        const std::time_t now = std::time(nullptr);
        char today[32];
        std::strftime(today, sizeof today, "%Y-%m-%d", std::gmtime(&now));
        date = today;
      }
      std::ostringstream prov;
      prov << "//   build/bench/learn_rhythm_patterns " << dir.string() << " --split " << split << " --clusters4 " << lo.clusters4
           << " --clusters3 " << lo.clusters3 << " --restarts " << lo.restarts << " --prior-bars " << lo.prior_bars << " --out audio/rhythm_patterns_data.h\n"
           << "// on " << date << ": " << files.size() << " files (" << bars << " annotated bars) of " << dir.filename().string()
           << ", split " << split << ":\n//  ";
      std::size_t width = 3;
      for (const FileData& f : files) {
        if (width + f.name.size() > 110) {
          prov << "\n//  ";
          width = 3;
        }
        prov << " " << f.name;
        width += f.name.size() + 1;
      }
      prov << "\n";
      write_header(out, patterns, prov.str());
      std::printf("wrote %zu patterns to %s\n", patterns.size(), out.string().c_str());
    }
  } catch (const cadence::Error& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
