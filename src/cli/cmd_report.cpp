#include "cli/cmd_report.h"

#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>

#include <CLI/CLI.hpp>

#include "audio/analyze.h"
#include "core/atomic_file.h"
#include "motion/bvh.h"
#include "sync/io/plan_file.h"
#include "sync/preview/report.h"

namespace cadence::cli {

void setup_report(CLI::App& sub, ReportCommandOptions& options) {
  sub.add_option("--motion", options.motion, "BVH to preview: a dance from `cadence dance`, or any clip")
      ->required()
      ->check(CLI::ExistingFile);
  sub.add_option("--music", options.music, "music file (WAV, FLAC, Ogg...); omit for a motion-only preview")
      ->check(CLI::ExistingFile);
  sub.add_option("--plan", options.plan, "plan JSON written by `cadence dance` (segments, speed ratios)")
      ->check(CLI::ExistingFile);
  sub.add_option("-o,--output", options.output, "the HTML page to write")->required();
  sub.add_option("--json", options.json, "also write the metrics as JSON");
  sub.add_option("--tolerance-ms", options.tolerance_ms, "beat match tolerance, ms")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  sub.add_option("--sigma-ms", options.sigma_ms, "sigma of the beat alignment score, ms")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  sub.add_option("--skeleton-fps", options.skeleton_fps, "stick-figure frames per second kept in the page")
      ->capture_default_str()
      ->check(CLI::Range(1.0, 240.0));
  sub.add_flag("-q,--quiet", options.quiet, "do not print the summary");
}

int run_report(const ReportCommandOptions& options) {
  namespace fs = std::filesystem;
  const fs::path output = options.output;
  for (const std::string& input : {options.motion, options.music, options.plan})
    if (!input.empty()) {
      refuse_same_file(output, input);
      if (!options.json.empty()) refuse_same_file(options.json, input);
    }

  const motion::Motion motion = motion::read_bvh(options.motion);
  std::optional<audio::MusicAnalysis> music;
  if (!options.music.empty()) {
    audio::AnalyzeOptions analyze;
    analyze.sections = true;  // the timeline's section bands
    music = audio::analyze_music(options.music, analyze);
  }
  sync::ReportInput input = sync::prepare_report_input(motion, music ? &*music : nullptr);
  input.title = "Cadence report: " + fs::path(options.motion).filename().string();
  input.motion_label = options.motion;
  if (music) {
    input.music_label = options.music;
    const fs::path page_dir = output.has_parent_path() ? output.parent_path() : fs::path(".");
    input.audio_src = sync::relative_url(options.music, page_dir);
  }

  if (!options.plan.empty()) {
    input.plan = sync::read_report_plan(options.plan);
    input.plan_label = options.plan;
  }

  sync::ReportOptions report_options;
  report_options.alignment.tolerance_s = options.tolerance_ms / 1000.0;
  report_options.alignment.sigma_s = options.sigma_ms / 1000.0;
  report_options.skeleton_fps = options.skeleton_fps;
  const sync::ReportMetrics metrics = sync::compute_report_metrics(input, report_options);
  sync::write_report_html(output, input, metrics, report_options);
  if (!options.json.empty()) {
    const std::string text = sync::report_metrics_json(metrics);
    write_file_atomically(options.json, [&](std::ostream& out) { out << text; });
  }
  if (!options.quiet) {
    if (music)
      for (const std::string& w : music->warnings) std::cerr << "warning: " << w << "\n";
    std::cout << sync::report_summary(metrics) << "wrote " << options.output
              << (options.json.empty() ? std::string() : " and " + options.json) << "\n";
  }
  return kExitOk;
}

Command add_report(CLI::App& app) {
  auto options = std::make_shared<ReportCommandOptions>();
  CLI::App* sub = app.add_subcommand(
      "report", "Write a self-contained HTML alignment preview: timelines, a stick figure playing with the "
                "music, and beat-alignment metrics (also as JSON with --json)");
  setup_report(*sub, *options);
  return make_command(sub, options, [](const auto& o) { return run_report(o); });
}

}  // namespace cadence::cli
