// `riser-worker`: runs riser cases. Local mode: --case FILE runs one case and writes its result.
#include <CLI/CLI.hpp>

#include "worker/local_run.h"

int main(int argc, char** argv) {
  CLI::App app{"riser-worker: runs riser cases (locally with --case)"};
  riser::worker::LocalRunOptions o;
  std::uint64_t seed = 0;
  app.add_option("--case", o.case_path, "case file (protobuf text format)");
  app.add_option("--set", o.overrides, "override a scalar field: path.to.field=value")->take_all();
  auto* seed_opt = app.add_option("--seed", seed, "random seed (replaces the case's)");
  app.add_option("--threads", o.threads, "solver threads")->check(CLI::PositiveNumber);
  app.add_option("--out", o.out_path, "result file (HDF5)")->required();
  app.add_option("--checkpoint-every", o.checkpoint_every_s,
                 "write a checkpoint every this many wall-clock seconds (riser scene)");
  app.add_option("--checkpoint", o.checkpoint_path, "checkpoint file (default OUT.checkpoint.h5)");
  app.add_option("--restart", o.restart_path,
                 "continue the run saved in this checkpoint (the case comes from it)");
  app.add_option("--stop-at-step", o.stop_at_step, "write a checkpoint at this step and stop");
  bool quiet = false;
  app.add_flag("--quiet", quiet, "no progress output");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : 2;
  }
  if (*seed_opt) o.seed = seed;
  o.progress = !quiet;
  return riser::worker::RunLocal(o);
}
