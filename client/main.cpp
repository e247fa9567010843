// `riser`: the command-line client. Parses flags and calls the client library.
#include <CLI/CLI.hpp>

#include <iostream>

#include "client/commands.h"

int main(int argc, char** argv) {
  CLI::App app{"riser: LES-DSMC simulation of gas-solid flow in CFB risers"};
  app.require_subcommand(1);

  std::string case_path;
  std::vector<std::string> overrides;
  bool json = false;
  auto* validate = app.add_subcommand(
      "validate", "Check a case file; list every error (exit 2) or print derived quantities");
  validate->add_option("CASE", case_path, "case file in protobuf text format")->required();
  validate->add_option("--set", overrides, "override a scalar field: path.to.field=value")
      ->take_all();
  validate->add_flag("--json", json, "machine-readable output");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : riser::client::kExitBadInput;
  }
  if (*validate) {
    return riser::client::RunValidate(case_path, overrides, json, std::cout, std::cerr);
  }
  return riser::client::kExitBadInput;
}
