#include "cli/cmd_annotate.h"

#include <cctype>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>

#include <unistd.h>

#include <CLI/CLI.hpp>

#include "cli/cmd_beats.h"
#include "core/error.h"
#include "motion/annotation.h"

namespace cadence::cli {

void setup_annotate(CLI::App& sub, AnnotateCliOptions& options) {
  sub.add_option("dir", options.directory, "directory searched recursively for *.bvh")->required();
  sub.add_option("-o,--output", options.output, "index file (default DIR/index.json); re-used if present");
  sub.add_option("--jobs", options.jobs, "worker threads, 0 = all cores")->capture_default_str()->check(CLI::NonNegativeNumber);
  sub.add_option("--window-s", options.window_s, "Short-Term PCA window, seconds; 0: automatic (local mean period)")
      ->capture_default_str();
  sub.add_option("--method", options.method, "stpca, global-pca or velocity")->capture_default_str();
}

int run_annotate(const AnnotateCliOptions& options) {
  namespace fs = std::filesystem;
  motion::AnnotateOptions o;
  o.beats = beat_options(options.method, options.window_s, 0);
  o.jobs = options.jobs;
  const fs::path output = options.output.empty() ? fs::path(options.directory) / "index.json" : fs::path(options.output);
  std::string extension = output.extension().string();
  for (char& ch : extension) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  if (extension == ".bvh")  // it could be one of the inputs
    throw ParameterError("annotate: -o " + output.string() + " must not be a .bvh file");

  motion::MotionIndex previous;
  std::error_code ec;
  if (fs::exists(output, ec)) {
    try {
      previous = motion::load_index(output);
      o.previous = &previous;
    } catch (const Error& e) {
      std::cerr << "warning: " << e.what() << "; annotating every clip again\n";
    }
  }
  const bool tty = ::isatty(STDERR_FILENO) == 1;
  if (tty)
    o.progress = [](int done, int total) {
      constexpr int kWidth = 30;
      const int filled = total > 0 ? done * kWidth / total : kWidth;
      std::cerr << "\rannotate [" << std::string(static_cast<std::size_t>(filled), '#')
                << std::string(static_cast<std::size_t>(kWidth - filled), '.') << "] " << done << "/" << total
                << std::flush;
    };
  const motion::AnnotateResult result = motion::annotate_directory(options.directory, o);
  if (tty && !result.index.clips.empty()) std::cerr << "\n";
  motion::save_index(result.index, output);
  for (const motion::ClipAnnotation& clip : result.index.clips)
    if (!clip.error.empty()) std::cerr << "error: " << clip.error << "\n";
  std::cout << "annotated " << result.annotated << ", re-used " << result.reused << ", failed " << result.failed
            << " of " << result.index.clips.size() << " clips -> " << output.string() << "\n";
  return result.failed > 0 ? kExitBadInput : kExitOk;
}

Command add_annotate(CLI::App& app) {
  auto options = std::make_shared<AnnotateCliOptions>();
  CLI::App* sub = app.add_subcommand(
      "annotate", "Annotate every *.bvh below DIR with its motion beats into a JSON index (incremental, parallel)");
  setup_annotate(*sub, *options);
  return make_command(sub, options, [](const auto& o) { return run_annotate(o); });
}

}  // namespace cadence::cli
