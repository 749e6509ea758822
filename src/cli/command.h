// How the CLI is assembled: each subcommand file (cmd_<name>.{h,cpp}) offers
//   Command add_<name>(CLI::App& app);
// which adds the subcommand, binds its options struct (owned by the returned closure) and returns the
// function that runs it. main() only collects these, parses, and maps exceptions to exit codes.
#pragma once

#include <functional>

namespace CLI {
class App;
}

namespace cadence::cli {

// Exit codes, documented in the README: 0 success, 1 bad input or data (or some files failed), 2 usage.
constexpr int kExitOk = 0;
constexpr int kExitBadInput = 1;
constexpr int kExitUsage = 2;

struct Command {
  CLI::App* app = nullptr;       // the subcommand, owned by the parent App
  std::function<int()> run;      // runs it with the parsed options; returns the exit code
};

}  // namespace cadence::cli
