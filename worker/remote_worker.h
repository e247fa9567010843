// `riser-worker --server ADDR --token-file F`: the lease loop. Leases a run, runs its case with the
// local runner while a heartbeat thread reports progress and renews the lease, then uploads the
// result HDF5 with its metrics (or reports the failure), and leases the next one.
//
// - A cancelled run or a lost lease (FAILED_PRECONDITION on a heartbeat) stops the run after its
//   current step; nothing is uploaded.
// - A diverged run or an invalid case fails the run for good (FailRun retryable = false, with the
//   reason); any other error is retryable.
// - `stop` (SIGTERM/SIGINT): the run finishes its step, writes a checkpoint and gives the lease
//   back with it (ReleaseRun); the next worker restarts from it with the same bits. Scenes other
//   than the riser have no checkpoint: they finish and upload first.
// - A lease with `has_checkpoint` restarts from the checkpoint fetched with DownloadCheckpoint.
// - The server unreachable: every call is retried with a growing pause (logged), never fatal.
#pragma once

#include <atomic>
#include <cstdint>
#include <string>

namespace riser::worker {

struct RemoteWorkerOptions {
  std::string server = "127.0.0.1:50051";
  std::string token_file;  // worker token (first token of the file)
  std::string tls_ca;      // PEM root certificates: TLS to the server (empty: plaintext)
  // Plaintext to a non-loopback server (the token crosses the network unencrypted); refused
  // without it.
  bool insecure_plaintext = false;
  int threads = 1;        // solver threads
  std::string worker_id;  // default host:pid
  std::string work_dir;   // where runs are staged (default: a fresh folder under the temp dir)
  bool once = false;      // handle at most one run, then exit
  std::uint32_t poll_ms = 10000;  // LeaseRun long-poll wait
  bool progress = true;           // progress lines of the run on stderr
  int max_message_bytes = 64 << 20;
};

// Runs the loop until `stop` (checked between calls and between solver steps) or, with `once`,
// until one run was handled. Returns the exit code: 0 stopped or done, 2 bad options (token file,
// CA file, work dir, plaintext to a non-loopback server without insecure_plaintext; or the server
// refused the token), 3 with `once` when the run could not be
// completed (failed, or its result not stored).
int RunRemoteWorker(const RemoteWorkerOptions& options, const std::atomic<bool>& stop);

}  // namespace riser::worker
