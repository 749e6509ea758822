// `cadence inspect FILE.bvh [--json]`: what a BVH clip holds — joints and their tree, channels and
// rotation orders, frames, frame time, fps, duration, character height and the up axis guess.
#pragma once

#include <string>

#include <nlohmann/json_fwd.hpp>

#include "cli/command.h"
#include "motion/motion.h"

namespace cadence::cli {

struct InspectOptions {
  std::string file;   // the BVH clip
  bool json = false;  // print JSON instead of text
};

// Binds the options of the `inspect` subcommand `sub` to `options`.
void setup_inspect(CLI::App& sub, InspectOptions& options);
// Reads the clip and prints the summary to stdout; returns the exit code. Throws ParseError/IoError.
int run_inspect(const InspectOptions& options);
// Adds the `inspect` subcommand to `app`.
Command add_inspect(CLI::App& app);

// The summary of a clip as JSON (keys carry units: "frame_time_s", "duration_s") and as text.
nlohmann::json inspect_json(const motion::Motion& motion, const std::string& file);
std::string inspect_text(const motion::Motion& motion, const std::string& file);

}  // namespace cadence::cli
