// How the CLI is assembled: each subcommand file (cmd_<name>.{h,cpp}) offers
//   Command add_<name>(CLI::App& app);
// which adds the subcommand, binds its options struct (owned by the returned closure) and returns the
// function that runs it. main() only collects these, parses, and maps exceptions to exit codes.
#pragma once

#include <functional>
#include <memory>

#include <CLI/CLI.hpp>

namespace cadence::cli {

// Exit codes, documented in the README: 0 success, 1 bad input or data (or some files failed), 2 usage.
constexpr int kExitOk = 0;
constexpr int kExitBadInput = 1;
constexpr int kExitUsage = 2;

struct Command {
  CLI::App* app = nullptr;       // the subcommand, owned by the parent App
  std::function<int()> run;      // runs it with the parsed options; returns the exit code
};

// The Command for subcommand `sub`, whose options CLI11 writes into while parsing. The subcommand itself
// shares ownership of the options, so they live as long as the parser even where the returned Command is
// dropped (a use-after-free otherwise, found by ASan in tests_cli).
template <class Options, class Run>
Command make_command(CLI::App* sub, std::shared_ptr<Options> options, Run run) {
  sub->preparse_callback([options](std::size_t) {});
  return {sub, [options, run] { return run(*options); }};
}

}  // namespace cadence::cli
