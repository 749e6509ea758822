// `cadence annotate DIR [-o INDEX.json] [--jobs N] [--window-s S] [--method M] [--points P] [--shard I/N]`: annotates
// every *.bvh below DIR with its motion beats into one JSON index (motion/annotation.h). Parallel across
// files, incremental (clips unchanged since the existing index are not re-read), a progress bar on a
// terminal only, failures reported on stderr and in the index (exit code 1), the index written
// atomically. `--shard I/N -o PART.json` annotates shard I (0-based) of N, one task of a job array;
// `cadence annotate --merge PART.json... -o INDEX.json` joins the parts into the whole index.
#pragma once

#include <string>
#include <vector>

#include "cli/command.h"
#include "motion/motion_beats.h"

namespace cadence::cli {

struct AnnotateCliOptions {
  std::string directory;
  std::string output;   // empty: DIR/index.json
  int jobs = 0;         // 0: all cores
  double window_s = motion::MotionBeatOptions{}.window_s;
  std::string method = "stpca";
  std::string points = "joints";         // --points: joints or roles (motion::BeatPoints)
  std::string shard;                // "I/N", empty: every file
  std::vector<std::string> merge;   // part files to join (then no DIR)
};

void setup_annotate(CLI::App& sub, AnnotateCliOptions& options);
// Exit code kExitOk, or kExitBadInput when some clip failed (the index is still written).
int run_annotate(const AnnotateCliOptions& options);
Command add_annotate(CLI::App& app);

}  // namespace cadence::cli
