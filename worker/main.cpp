// `riser-worker`: runs riser cases. Local mode: --case FILE runs one case and writes its result.
// Service mode: --server ADDR --token-file F leases runs from riser-server, runs them and uploads
// the results (worker/remote_worker.h).
#include <CLI/CLI.hpp>

#include <atomic>
#include <csignal>
#include <iostream>

#include "worker/local_run.h"
#include "worker/remote_worker.h"

namespace {
std::atomic<bool> g_stop{false};
static_assert(std::atomic<bool>::is_always_lock_free, "set from a signal handler");
void OnSignal(int) { g_stop.store(true); }
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "riser-worker: runs riser cases, locally with --case, or for riser-server with --server"};
  riser::worker::LocalRunOptions o;
  riser::worker::RemoteWorkerOptions remote;
  std::uint64_t seed = 0;
  auto* case_opt = app.add_option("--case", o.case_path, "case file (protobuf text format)");
  app.add_option("--set", o.overrides, "override a scalar field: path.to.field=value")->take_all();
  auto* seed_opt = app.add_option("--seed", seed, "random seed (replaces the case's)");
  app.add_option("--threads", o.threads, "solver threads")->check(CLI::PositiveNumber);
  app.add_option("--out", o.out_path, "result file (HDF5); required with --case or --restart");
  app.add_option("--checkpoint-every", o.checkpoint_every_s,
                 "write a checkpoint every this many wall-clock seconds (riser scene)");
  app.add_option("--checkpoint", o.checkpoint_path, "checkpoint file (default OUT.checkpoint.h5)");
  app.add_option("--restart", o.restart_path,
                 "continue the run saved in this checkpoint (the case comes from it)");
  app.add_option("--stop-at-step", o.stop_at_step, "write a checkpoint at this step and stop");
  bool quiet = false;
  app.add_flag("--quiet", quiet, "no progress output");

  auto* server_opt =
      app.add_option("--server", remote.server, "lease runs from riser-server at ADDR (host:port)")
          ->group("Service mode");
  app.add_option("--token-file", remote.token_file,
                 "file holding the worker token (its first token is sent)")
      ->group("Service mode");
  app.add_option("--worker-id", remote.worker_id, "name of this worker (default host:pid)")
      ->group("Service mode");
  app.add_option("--work-dir", remote.work_dir,
                 "folder where runs are staged (default: a fresh folder under the temp dir)")
      ->group("Service mode");
  app.add_flag("--once", remote.once, "handle at most one run, then exit")->group("Service mode");
  app.add_option("--tls-ca", remote.tls_ca, "PEM root certificates: connect with TLS")
      ->group("Service mode");
  app.add_flag("--insecure-plaintext", remote.insecure_plaintext,
               "send the token without TLS to a server that is not on loopback (trusted networks "
               "only)")
      ->group("Service mode");
  app.add_option("--poll-ms", remote.poll_ms, "LeaseRun long-poll wait, ms (at most 30000)")
      ->group("Service mode")
      ->check(CLI::Range(1u, 30000u));
  server_opt->excludes(case_opt);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : 2;
  }
  if (*server_opt) {
    if (remote.token_file.empty()) {
      std::cerr << "riser-worker: --server needs --token-file (the worker token)\n";
      return 2;
    }
    if (!o.restart_path.empty() || !o.overrides.empty() || *seed_opt || !o.out_path.empty() ||
        o.stop_at_step > 0) {
      std::cerr << "riser-worker: --server runs what the server leases: --set, --seed, --out, "
                   "--restart and --stop-at-step belong to local runs\n";
      return 2;
    }
    remote.threads = o.threads;
    remote.progress = !quiet;
    std::signal(SIGTERM, OnSignal);
    std::signal(SIGINT, OnSignal);
    return riser::worker::RunRemoteWorker(remote, g_stop);
  }
  if (*seed_opt) o.seed = seed;
  o.progress = !quiet;
  return riser::worker::RunLocal(o);
}
