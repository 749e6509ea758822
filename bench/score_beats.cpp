// Scores the beat tracker on a corpus directory of NAME.{wav,flac} + NAME.beats (+ NAME.tempo), with
// mir_eval's definitions (mir_eval.beat, Raffel et al., ISMIR 2014; Davies, Degara & Plumbley, "Evaluation
// methods for musical audio beat tracking algorithms", QMUL tech. report C4DM-TR-09-06, 2009):
//   F     beat F-measure, one-to-one matches within +-70 ms (mir_eval.beat.f_measure);
//   CMLt  correct metrical level, total: share of beats whose phase error is below 17.5 % of the reference
//         inter-beat interval and whose interval differs from it by less than 17.5 %
//         (mir_eval.beat.continuity, continuity_phase_threshold = continuity_period_threshold = 0.175);
//   AMLt  the same, best over the reference at the annotated level, the off-beat, double tempo and the two
//         half tempi (allowed metrical levels);
// beats in the first 5 s ignored for all of them (mir_eval.beat.trim_beats). Tempo: Acc1 within 4 %,
// Acc2 within 4 % of x1, x2, x1/2, x3, x1/3. Also the mean signed offset of matched beats, the track
// confidence and whether the "no steady beat" warning was given.
//
// Split (the tuning rule of docs/music-analysis.md): --split tune keeps the files whose FNV-1a 32-bit hash
// of the base name (file name without extension, e.g. "d2_house_118") is even, --split test the odd ones.
// Optionally scores another tracker's output: --other DIR holds NAME.txt files with one beat time per line.
//
//   score_beats CORPUS_DIR [--split all|tune|test] [--other DIR --other-name NAME] [--tempo-hint BPM]
//               [--prior-center BPM] [--prior-width OCTAVES] [--metrical-check on|off] [--rhythm-phase on|off]
//               [--diff-frames N] [--max-filter-bands N] [--onset-smoothing S]   (to tune on a split)
// (score_beats --help lists them.) Prints one row per file and the means; exit code 0 (it is a report, not
// a test), 2 on bad usage.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "audio/analyze.h"
#include "bench/corpus.h"
#include "core/beat_metrics.h"
#include "core/error.h"

namespace fs = std::filesystem;
using cadence::bench::corpus_files;
using cadence::bench::read_times;

namespace {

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

// mir_eval.beat._get_reference_beat_variations: annotated, off-beat, double, half (odd), half (even).
std::vector<std::vector<double>> reference_variations(const std::vector<double>& ref) {
  std::vector<double> dbl;
  for (std::size_t i = 0; i < ref.size(); ++i) {
    dbl.push_back(ref[i]);
    if (i + 1 < ref.size()) dbl.push_back(0.5 * (ref[i] + ref[i + 1]));
  }
  std::vector<double> off, half_odd, half_even;
  for (std::size_t i = 1; i < dbl.size(); i += 2) off.push_back(dbl[i]);
  for (std::size_t i = 0; i < ref.size(); ++i) (i % 2 == 0 ? half_odd : half_even).push_back(ref[i]);
  return {ref, off, dbl, half_odd, half_even};
}

// Total continuity accuracy of est against one reference (the loop of mir_eval.beat.continuity).
double continuity_total(const std::vector<double>& ref, const std::vector<double>& est, double threshold = 0.175) {
  if (ref.size() < 2 || est.size() < 2) return 0.0;
  const std::size_t n_annotations = std::max(ref.size(), est.size());
  std::vector<bool> used(ref.size(), false);
  std::size_t successes = 0;
  for (std::size_t m = 0; m < est.size(); ++m) {
    std::size_t nearest = 0;
    for (std::size_t k = 1; k < ref.size(); ++k)
      if (std::abs(est[m] - ref[k]) < std::abs(est[m] - ref[nearest])) nearest = k;
    if (used[nearest]) continue;
    const bool first = m == 0 || nearest == 0;
    const double ref_interval = first && nearest + 1 < ref.size() ? ref[nearest + 1] - ref[nearest]
                                                                  : ref[nearest] - ref[nearest - 1];
    const double est_interval = first && m + 1 < est.size() ? est[m + 1] - est[m] : est[m] - est[m - 1];
    if (!(ref_interval > 0.0)) continue;
    const double phase = std::abs(est[m] - ref[nearest]) / ref_interval;
    const double period = std::abs(1.0 - est_interval / ref_interval);
    if (phase < threshold && period < threshold) {
      used[nearest] = true;
      ++successes;
    }
  }
  return static_cast<double>(successes) / static_cast<double>(n_annotations);
}

struct Scores {
  double f = 0.0, cmlt = 0.0, amlt = 0.0;
};

Scores score(const std::vector<double>& ref5, const std::vector<double>& est5) {
  Scores s;
  s.f = cadence::beat_f_measure(ref5, est5, 0.070);
  const auto variations = reference_variations(ref5);
  s.cmlt = continuity_total(variations[0], est5);
  for (const auto& v : variations) s.amlt = std::max(s.amlt, continuity_total(v, est5));
  return s;
}

bool has_warning(const cadence::audio::MusicAnalysis& a, const std::string& what) {
  for (const auto& w : a.warnings)
    if (w.find(what) != std::string::npos) return true;
  return false;
}

struct Config {
  fs::path dir, other;
  std::string other_name = "other", split = "all";
  cadence::audio::AnalyzeOptions options;
  nlohmann::json manifest;  // optional manifest.json with per-file "downbeats" (bar starts, s) and "meter"
};

struct Totals {
  Scores sum, sum_other;
  double sum_conf = 0.0, min_conf = std::numeric_limits<double>::infinity(), sum_down_f = 0.0;
  int files = 0, acc1 = 0, acc2 = 0, other_acc1 = 0, warned = 0, meter_ok = 0, down_files = 0;
};

std::vector<double> reference_downbeats(const nlohmann::json& manifest, const std::string& name, int& meter) {
  std::vector<double> out;
  if (!manifest.is_array()) return out;
  for (const auto& e : manifest)
    if (e.value("name", "") == name) {
      meter = e.value("meter", 0);
      if (e.contains("downbeats")) out = e["downbeats"].get<std::vector<double>>();
    }
  return out;
}

// Analyzes one file, prints its row and adds it to the totals.
void score_file(const fs::path& file, const Config& c, Totals& t) {
  const std::string name = file.stem().string();
  const std::vector<double> ref = read_times(fs::path(file).replace_extension(".beats"));
  const double ref_bpm = read_number(fs::path(file).replace_extension(".tempo"));
  cadence::audio::MusicAnalysis a;
  try {
    a = cadence::audio::analyze_music(file, c.options);
  } catch (const cadence::Error& e) {
    std::printf("%-44s error: %s\n", name.c_str(), e.what());
    return;
  }
  const auto ref5 = cadence::trim_beats(ref, 5.0);
  const auto est5 = cadence::trim_beats(a.beat_times_s, 5.0);
  const Scores s = score(ref5, est5);
  const bool ok1 = tempo_ok(a.tempo_bpm, ref_bpm);
  bool ok2 = false;
  for (double m : {1.0, 2.0, 0.5, 3.0, 1.0 / 3.0}) ok2 = ok2 || tempo_ok(a.tempo_bpm, ref_bpm * m);
  ++t.files;
  t.sum.f += s.f;
  t.sum.cmlt += s.cmlt;
  t.sum.amlt += s.amlt;
  t.acc1 += ok1;
  t.acc2 += ok2;
  t.sum_conf += a.confidence;
  t.min_conf = std::min(t.min_conf, a.confidence);
  t.warned += has_warning(a, "no steady beat");
  int meter = 0;
  const auto ref_down = cadence::trim_beats(reference_downbeats(c.manifest, name, meter), 5.0);
  double down_f = -1.0;
  if (!ref_down.empty()) {
    down_f = cadence::beat_f_measure(ref_down, cadence::trim_beats(a.downbeat_times_s, 5.0), 0.070);
    t.sum_down_f += down_f;
    t.meter_ok += a.beats_per_bar == meter;
    ++t.down_files;
  }
  std::printf("%-44s %7.2f %7.2f %6.3f %6.3f %6.3f %5s %5s %8.1f %5.2f %4d %6.3f", name.c_str(), ref_bpm, a.tempo_bpm,
              s.f, s.cmlt, s.amlt, ok1 ? "yes" : "no", ok2 ? "yes" : "no", 1000.0 * mean_offset(ref5, est5),
              a.confidence, a.beats_per_bar, down_f);
  if (!c.other.empty()) {
    const std::vector<double> est = read_times(c.other / (name + ".txt"));
    const Scores so = score(ref5, cadence::trim_beats(est, 5.0));
    const double bpm_o = est.size() >= 2 ? cadence::audio::tempo_from_beats(est) : 0.0;
    t.sum_other.f += so.f;
    t.sum_other.amlt += so.amlt;
    t.other_acc1 += tempo_ok(bpm_o, ref_bpm);
    std::printf(" | %-6s %6.3f %6.3f %7.2f", "", so.f, so.amlt, bpm_o);
  }
  std::printf("\n");
}

void print_summary(const Config& c, const Totals& t) {
  const double n = std::max(1.0, static_cast<double>(t.files));
  std::printf("%s (%d files, split %s): mean F %.3f, CMLt %.3f, AMLt %.3f, tempo Acc1 %d/%d = %.3f, Acc2 %d/%d, "
              "confidence mean %.2f min %.2f, 'no steady beat' on %d",
              c.dir.filename().string().c_str(), t.files, c.split.c_str(), t.sum.f / n, t.sum.cmlt / n, t.sum.amlt / n,
              t.acc1, t.files, t.acc1 / n, t.acc2, t.files, t.sum_conf / n, t.files ? t.min_conf : 0.0, t.warned);
  if (!c.other.empty())
    std::printf(" | %s: mean F %.3f, AMLt %.3f, tempo Acc1 %d/%d", c.other_name.c_str(), t.sum_other.f / n,
                t.sum_other.amlt / n, t.other_acc1, t.files);
  std::printf("\n");
  if (t.down_files > 0)
    std::printf("downbeats: mean F %.3f (+-70 ms, after 5 s), meter right on %d/%d\n", t.sum_down_f / t.down_files,
                t.meter_ok, t.down_files);
}

}  // namespace

int main(int argc, char** argv) {
  Config c;
  CLI::App app{"Scores the beat tracker on an annotated corpus directory (mir_eval's beat metrics)."};
  app.add_option("corpus", c.dir, "directory of NAME.{wav,flac} + NAME.beats (+ NAME.tempo, manifest.json)")
      ->required()->check(CLI::ExistingDirectory);
  app.add_option("--split", c.split, "which half: all, tune (even name hash), test (odd)")
      ->capture_default_str()->check(CLI::IsMember({"all", "tune", "test"}));
  app.add_option("--other", c.other, "directory of another tracker's NAME.txt beat times to score alongside")
      ->check(CLI::ExistingDirectory);
  app.add_option("--other-name", c.other_name, "column label of the other tracker")->capture_default_str();
  cadence::audio::TempoOptions& tempo = c.options.beats.tempo;
  app.add_option("--tempo-hint", tempo.tempo_hint_bpm, "tempo hint, BPM (0: none)")->capture_default_str();
  app.add_option("--prior-center", tempo.prior_center_bpm, "centre of the tempo prior, BPM")->capture_default_str();
  app.add_option("--prior-width", tempo.prior_width_octaves, "width of the tempo prior, octaves")->capture_default_str();
  const auto on_off = [&app](const std::string& name, bool& flag, const std::string& what) {
    app.add_option_function<std::string>(name, [&flag](const std::string& v) { flag = v == "on"; }, what + " (on|off, default on)")
        ->check(CLI::IsMember({"on", "off"}));
  };
  on_off("--metrical-check", c.options.beats.metrical_check, "the metrical check");
  on_off("--rhythm-phase", c.options.beats.rhythm_phase, "the rhythm-pattern phase decision");
  app.add_option("--diff-frames", c.options.onset.diff_frames, "onset: frames between compared spectra")->capture_default_str();
  app.add_option("--max-filter-bands", c.options.onset.max_filter_bands, "onset: SuperFlux maximum filter width, bands")
      ->capture_default_str();
  app.add_option("--onset-smoothing", c.options.beats.onset_smoothing_s, "beats: onset envelope smoothing, s")->capture_default_str();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  if (std::ifstream m(c.dir / "manifest.json"); m) c.manifest = nlohmann::json::parse(m, nullptr, false);
  std::printf("%-44s %7s %7s %6s %6s %6s %5s %5s %8s %5s %4s %6s", "file", "refBPM", "estBPM", "F", "CMLt", "AMLt",
              "acc1", "acc2", "off_ms", "conf", "bpb", "downF");
  if (!c.other.empty()) std::printf(" | %-6s %6s %6s %7s", c.other_name.c_str(), "F", "AMLt", "BPM");
  std::printf("\n");
  Totals totals;
  for (const fs::path& file : corpus_files(c.dir, c.split)) score_file(file, c, totals);
  print_summary(c, totals);
  return 0;
}
