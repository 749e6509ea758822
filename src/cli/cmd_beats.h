// `cadence beats FILE.bvh [--json OUT] [--curve OUT.csv] [--window-s S] [--method M] [--component K]`:
// the motion beats of one clip (motion/motion_beats.h): tempo, beat frames and times, confidence, the PC
// used. Prints a summary; --json writes the clip's annotation with the keys of the index ("-" = stdout);
// --curve writes the connected PC curve with the beats marked as CSV.
#pragma once

#include <string>

#include "cli/command.h"
#include "motion/motion_beats.h"

namespace cadence::cli {

struct BeatsOptions {
  std::string file;           // the BVH clip
  std::string json_path;      // empty: none; "-": stdout
  std::string curve_path;     // empty: none
  double window_s = motion::MotionBeatOptions{}.window_s;
  std::string method = "stpca";
  int component = 0;          // 0: automatic choice
};

void setup_beats(CLI::App& sub, BeatsOptions& options);
// Throws ParameterError for a bad method/window, ParseError/IoError for the clip or the outputs.
int run_beats(const BeatsOptions& options);
Command add_beats(CLI::App& app);

// The library options the CLI options stand for; throws ParameterError for an unknown method.
motion::MotionBeatOptions beat_options(const std::string& method, double window_s, int component);

}  // namespace cadence::cli
