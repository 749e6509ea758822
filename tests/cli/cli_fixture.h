// Runs the CLI's option parsing on a std::vector<std::string>, as main() does on argv, without a process.
#pragma once

#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "cli/command.h"

namespace cadence::test {

// Parses `args` (without the program name) into `app`; returns the exit code main() would give for a
// parse failure (kExitUsage), or -1 when parsing succeeded.
inline int parse_cli(CLI::App& app, std::vector<std::string> args) {
  std::reverse(args.begin(), args.end());  // CLI11 takes the arguments back to front
  try {
    app.parse(args);
  } catch (const CLI::ParseError& e) {
    return e.get_exit_code() == 0 ? cli::kExitOk : cli::kExitUsage;
  }
  return -1;
}

}  // namespace cadence::test
