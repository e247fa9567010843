// `riser`: the command-line client. Parses flags and calls the client library.
#include <CLI/CLI.hpp>

#include <iostream>

#include "client/analyze_command.h"
#include "client/commands.h"
#include "client/report_command.h"
#include "client/service_commands.h"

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

  std::string signal_path;
  riser::client::AnalyzeOptions analyze_opts;
  auto* analyze = app.add_subcommand(
      "analyze", "Cluster statistics, PSD and wavelet analysis of each column of a CSV signal");
  analyze
      ->add_option("SIGNAL", signal_path, "CSV file: a header line of names, one column per probe")
      ->required();
  analyze->add_option("--rate", analyze_opts.rate_hz, "sampling rate of the rows, Hz")->required();
  analyze->add_flag("--json", analyze_opts.json, "machine-readable output");
  analyze->add_option("--sigma", analyze_opts.sigma,
                      "cluster threshold: mean + K sigma (default 2)");
  analyze->add_option("--wavelet", analyze_opts.wavelet,
                      "Daubechies wavelet db1..db20 (default db4)");
  analyze->add_option("--levels", analyze_opts.levels, "wavelet levels (default 7)");
  analyze->add_option("--mode", analyze_opts.mode,
                      "wavelet boundary mode as PyWavelets' (default periodization)");
  analyze->add_option("--segment", analyze_opts.segment,
                      "Welch segment length in samples (default 2 floor(N/9): 8 segments)");
  analyze->add_option("--permutations", analyze_opts.permutations,
                      "permuted copies of the noise null model (default 200)");
  analyze->add_option("--null-seed", analyze_opts.null_seed,
                      "seed of the permutations (default 1853189228)");
  analyze->add_option("--max-cluster-hz", analyze_opts.max_cluster_hz,
                      "only wavelet levels whose band starts below this; 0 (default): no cap");

  std::string result_path, report_dir;
  auto* report = app.add_subcommand(
      "report", "PNG figures like the seed paper's and a page with the cluster metrics of a run");
  report->add_option("RESULT", result_path, "result file (HDF5) of a run")->required();
  report->add_option("-o,--out", report_dir, "output folder for the figures and the page")
      ->required();

  // submit, status, watch, runs, cancel, metrics, ensemble, download: riser-server's client.
  riser::client::ServiceCommands service(app);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : riser::client::kExitBadInput;
  }
  if (*validate) {
    return riser::client::RunValidate(case_path, overrides, json, std::cout, std::cerr);
  }
  if (*analyze) {
    return riser::client::RunAnalyze(signal_path, analyze_opts, std::cout, std::cerr);
  }
  if (*report) {
    return riser::client::RunReport(result_path, report_dir, std::cout, std::cerr);
  }
  if (const auto rc = service.Run(std::cout, std::cerr)) return *rc;
  return riser::client::kExitBadInput;
}
