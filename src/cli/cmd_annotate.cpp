#include "cli/cmd_annotate.h"

#include <cctype>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include <unistd.h>

#include <CLI/CLI.hpp>

#include "cli/cmd_beats.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "motion/annotation.h"

namespace cadence::cli {

void setup_annotate(CLI::App& sub, AnnotateCliOptions& options) {
  sub.add_option("dir", options.directory, "directory searched recursively for *.bvh");
  sub.add_option("-o,--output", options.output,
                 "index file (default DIR/index.json; required with --shard and --merge); re-used if present");
  sub.add_option("--jobs", options.jobs, "worker threads, 0 = all cores")->capture_default_str()->check(CLI::NonNegativeNumber);
  sub.add_option("--window-s", options.window_s, "Short-Term PCA window, seconds; 0: automatic (local mean period)")
      ->capture_default_str();
  sub.add_option("--method", options.method, "stpca, global-pca or velocity")->capture_default_str();
  sub.add_option("--points", options.points,
                 "joints (every joint of the rig) or roles (one body for every rig that maps: the same beats on any rig)")
      ->capture_default_str();
  sub.add_option("--shard", options.shard, "I/N: annotate only shard I (0 <= I < N) of N, into a part for --merge");
  sub.add_option("--merge", options.merge, "join these shard parts (every shard of one run) into the index -o");
}

namespace {

// "I/N" -> {I, N}; throws ParameterError unless 0 <= I < N.
std::pair<int, int> parse_shard(const std::string& text) {
  const std::size_t slash = text.find('/');
  int index = -1, count = 0;
  try {
    std::size_t used_index = 0, used_count = 0;
    if (slash != std::string::npos) {
      index = std::stoi(text.substr(0, slash), &used_index);
      count = std::stoi(text.substr(slash + 1), &used_count);
    }
    if (used_index != slash || used_count != text.size() - slash - 1) count = 0;
  } catch (const std::exception&) {
    count = 0;
  }
  if (count < 1 || index < 0 || index >= count)
    throw ParameterError("annotate: --shard expects I/N with 0 <= I < N, found '" + text + "'");
  return {index, count};
}

int total_seen(const motion::AnnotateResult& result) { return result.annotated + result.reused + result.failed; }

void report_failures(const motion::MotionIndex& index) {
  for (const motion::ClipAnnotation& clip : index.clips)
    if (!clip.error.empty()) std::cerr << "error: " << clip.error << "\n";
}

int run_merge(const AnnotateCliOptions& options) {
  if (!options.directory.empty()) throw ParameterError("annotate: --merge joins part files; give no DIR");
  if (options.output.empty()) throw ParameterError("annotate: --merge needs -o INDEX.json");
  std::vector<motion::MotionIndex> parts;
  for (const std::string& name : options.merge) {
    refuse_same_file(options.output, name);
    parts.push_back(motion::load_index(name));
  }
  const motion::MotionIndex index = motion::merge_index_parts(parts, options.merge);
  motion::save_index(index, options.output);
  report_failures(index);
  std::cout << "merged " << parts.size() << " parts, " << index.clips.size() << " clips (failed "
            << index.failure_count() << ") -> " << options.output << "\n";
  return index.failure_count() > 0 ? kExitBadInput : kExitOk;
}

}  // namespace

int run_annotate(const AnnotateCliOptions& options) {
  namespace fs = std::filesystem;
  if (!options.merge.empty()) return run_merge(options);
  if (options.directory.empty()) throw ParameterError("annotate: DIR is required (or --merge PART.json...)");
  std::error_code ec;
  // Before the output's temporary file is created (its folder may be DIR).
  if (!fs::is_directory(options.directory, ec)) throw IoError(options.directory + ": not a directory");
  motion::AnnotateOptions o;
  o.beats = beat_options(options.method, options.window_s, 0);
  if (!motion::parse_beat_points(options.points, o.beats.points))
    throw ParameterError("annotate: --points must be joints or roles, got \"" + options.points + "\"");
  o.jobs = options.jobs;
  if (!options.shard.empty()) {
    std::tie(o.shard_index, o.shard_count) = parse_shard(options.shard);
    if (options.output.empty()) throw ParameterError("annotate: --shard needs -o PART.json");
  }
  const fs::path output = options.output.empty() ? fs::path(options.directory) / "index.json" : fs::path(options.output);
  std::string extension = output.extension().string();
  for (char& ch : extension) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  if (extension == ".bvh")  // it could be one of the inputs
    throw ParameterError("annotate: -o " + output.string() + " must not be a .bvh file");

  motion::MotionIndex previous;
  if (fs::exists(output, ec)) {
    try {
      previous = motion::load_index(output);
      o.previous = &previous;  // re-use is by path and content, so a part of another shard is harmless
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
  // The index goes to the file clip by clip as the clips finish (memory independent of the file count);
  // the temporary file only replaces the old index once complete.
  std::vector<std::string> failures;
  motion::AnnotateResult result;
  motion::retain_freed_memory();  // no page faults per clip for its freed and re-allocated arrays
  write_file_atomically(output, [&](std::ostream& out) {
    motion::IndexWriter writer{out};
    o.on_clip = [&](const motion::ClipAnnotation& clip) {
      writer.add(clip);
      if (!clip.error.empty()) failures.push_back(clip.error);
    };
    result = motion::annotate_directory(options.directory, o);
    writer.finish(result.index);
  });
  if (tty && total_seen(result) > 0) std::cerr << "\n";
  for (const std::string& failure : failures) std::cerr << "error: " << failure << "\n";
  std::cout << "annotated " << result.annotated << ", re-used " << result.reused << ", failed " << result.failed
            << " of " << total_seen(result) << " clips -> " << output.string() << "\n";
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
