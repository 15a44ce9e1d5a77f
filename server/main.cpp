// amsim: one binary, several subcommands (run, compare, model, presets, schema, study, serve, runs, controller,
// dds-echo).
// Each subcommand registers itself with CLI11; a failing one throws CLI::RuntimeError with
// its exit code after printing its own message.
#include "amsim/version.hpp"
#include "server/cli/controller_command.hpp"
#include "server/cli/run_commands.hpp"
#include "server/cli/runs_command.hpp"
#include "server/cli/study_command.hpp"
#include "server/dds/echo_command.hpp"
#include "server/serve_command.hpp"

#include <CLI/CLI.hpp>

int main(int argc, char** argv) {
  CLI::App app{"amsim: aerial manipulator simulation (ANFTSMC+NDO, NFTSMC, SMC)"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "amsim " + std::string(amsim::kVersion));
  amsim::cli::addRunCommands(app);
  amsim::cli::addStudyCommand(app);
  amsim::dds::addEchoCommand(app);
  amsim::server::addServeCommand(app);
  amsim::cli::addRunsCommand(app);
  amsim::cli::addControllerCommand(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  return 0;
}
