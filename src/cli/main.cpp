// The `cadence` command line: assembles the subcommands, parses, maps errors to exit codes.
#include <exception>
#include <iostream>
#include <vector>

#include <CLI/CLI.hpp>

#include "cli/command.h"
#include "core/error.h"
// Subcommands (one file each):
#include "cli/cmd_inspect.h"
#include "cli/cmd_analyze.h"
#include "cli/cmd_beats.h"
#include "cli/cmd_annotate.h"
#include "cli/cmd_report.h"
#include "cli/cmd_dance.h"
#include "cli/cmd_retarget.h"
#include "cli/cmd_scene.h"

int main(int argc, char** argv) {
  using namespace cadence::cli;
  CLI::App app{"cadence: make a motion-capture character dance on the beat of a music file.\n"
               "Annotates BVH clips with motion beats (Short-Term PCA), analyzes music beats, "
               "synthesizes a beat-aligned BVH and previews the alignment."};
  app.set_version_flag("--version", std::string("cadence ") + CADENCE_VERSION);
  app.require_subcommand(1);

  std::vector<Command> commands = {
      add_inspect(app),
      add_analyze(app),
      add_beats(app),
      add_annotate(app),
      add_report(app),
      add_dance(app),
      add_retarget(app),
      add_scene(app),
  };

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? kExitOk : kExitUsage;
  }
  try {
    for (const Command& command : commands)
      if (command.app->parsed()) return command.run();
  } catch (const cadence::ParameterError& e) {
    std::cerr << "error: " << e.what() << "\n";
    return kExitUsage;
  } catch (const cadence::Error& e) {
    std::cerr << "error: " << e.what() << "\n";
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    return kExitBadInput;
  }
  return kExitUsage;
}
