// Every subcommand of the `riser` CLI, in the order `riser --help` lists them, and the set that
// registers a list of them on an app and runs the one the command line chose.
#pragma once

#include <CLI/CLI.hpp>

#include <iosfwd>
#include <memory>
#include <optional>
#include <vector>

#include "client/command.h"

namespace riser::client {

using CommandList = std::vector<std::unique_ptr<Command>>;

// One factory per file in client/commands/.
std::unique_ptr<Command> NewValidateCommand();
std::unique_ptr<Command> NewAnalyzeCommand();
std::unique_ptr<Command> NewReportCommand();
std::unique_ptr<Command> NewReproduceCommand();
std::unique_ptr<Command> NewSubmitCommand();
std::unique_ptr<Command> NewStatusCommand();
std::unique_ptr<Command> NewWatchCommand();
std::unique_ptr<Command> NewRunsCommand();
std::unique_ptr<Command> NewCancelCommand();
std::unique_ptr<Command> NewMetricsCommand();
std::unique_ptr<Command> NewEnsembleCommand();
std::unique_ptr<Command> NewDownloadCommand();

// The local commands (validate, analyze, report, reproduce), then the service commands.
CommandList AllCommands();
// The commands that talk to riser-server: submit, status, watch, runs, cancel, metrics,
// ensemble, download.
CommandList ServiceCommandList();

// Registers each command of a list on `app` in order; Run() runs the one that was parsed.
class CommandSet {
 public:
  CommandSet(CLI::App& app, CommandList commands);

  // The exit code of the command the parsed command line named, or nullopt when it named none of
  // this set's.
  std::optional<int> Run(std::ostream& out, std::ostream& err);

 private:
  CommandList commands_;
};

}  // namespace riser::client
