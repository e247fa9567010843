// The `riser` CLI's commands that talk to riser-server: submit, status, watch, runs, cancel,
// metrics, ensemble, download. Each takes the server address and the client token from flags or
// the environment, prints a table (or --json, --csv) and returns the exit code: 0 done, 2 bad
// input (invalid case, unknown id, refused token), 3 server unavailable or the run failed.
#pragma once

#include <CLI/CLI.hpp>

#include <iosfwd>
#include <memory>
#include <optional>

namespace riser::client {

// Registers the service subcommands on `app`; Run() runs the one that was parsed.
class ServiceCommands {
 public:
  explicit ServiceCommands(CLI::App& app);
  ~ServiceCommands();
  ServiceCommands(const ServiceCommands&) = delete;
  ServiceCommands& operator=(const ServiceCommands&) = delete;

  // The exit code of the service subcommand given on the command line, or nullopt when the
  // command line named another subcommand.
  std::optional<int> Run(std::ostream& out, std::ostream& err);

 private:
  struct State;
  std::unique_ptr<State> s_;
};

}  // namespace riser::client
