// A subcommand of the `riser` CLI: Register() adds it, its options and flags to the app before
// parsing; Run() runs it with what was parsed and returns the process exit code.
#pragma once

#include <CLI/CLI.hpp>

#include <iosfwd>

namespace riser::client {

// Exit codes of every command: 0 done, 2 bad input (invalid case, bad flags, unknown id, refused
// token), 3 server unavailable or failed (or the run failed).
inline constexpr int kExitOk = 0;
inline constexpr int kExitBadInput = 2;
inline constexpr int kExitFailed = 3;

class Command {
 public:
  virtual ~Command() = default;
  // Adds the subcommand with its options and flags to `app`; they bind to this object.
  virtual void Register(CLI::App& app) = 0;
  // Runs the subcommand with the parsed options; returns the exit code.
  virtual int Run(std::ostream& out, std::ostream& err) = 0;
  // Whether the parsed command line named this subcommand.
  bool Chosen() const { return sub_ != nullptr && static_cast<bool>(*sub_); }

 protected:
  CLI::App* sub_ = nullptr;  // the subcommand Register() added
};

}  // namespace riser::client
