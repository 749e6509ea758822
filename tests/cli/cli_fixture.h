// Runs the CLI's option parsing on a std::vector<std::string>, as main() does on argv, without a process.
#pragma once

#include <ostream>
#include <sstream>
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

// Captures what is written to `stream` (std::cout, std::cerr) while alive, into `buffer`; the stream's
// own buffer is put back on destruction, also when the code under test throws.
struct CaptureStream {
  std::ostream& stream;
  std::ostringstream buffer;
  std::streambuf* old;
  explicit CaptureStream(std::ostream& s) : stream(s), old(s.rdbuf(buffer.rdbuf())) {}
  CaptureStream(const CaptureStream&) = delete;
  CaptureStream& operator=(const CaptureStream&) = delete;
  ~CaptureStream() { stream.rdbuf(old); }
};

}  // namespace cadence::test
