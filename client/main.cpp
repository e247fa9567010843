// `riser`: the command-line client. Registers every command of client/commands/, parses the
// command line and runs the command it names.
#include <CLI/CLI.hpp>

#include <iostream>

#include "client/command.h"
#include "client/command_list.h"

int main(int argc, char** argv) {
  CLI::App app{"riser: LES-DSMC simulation of gas-solid flow in CFB risers"};
  app.require_subcommand(1);
  riser::client::CommandSet commands(app, riser::client::AllCommands());
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : riser::client::kExitBadInput;
  }
  return commands.Run(std::cout, std::cerr).value_or(riser::client::kExitBadInput);
}
