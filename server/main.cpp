// `riser-server`: hosts the riser.v1.Riser gRPC service. Parses flags and calls the library.
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <thread>

#include "rpc/token_file.h"
#include "server/riser_service.h"

namespace {
volatile std::sig_atomic_t g_stop = 0;
void OnSignal(int) { g_stop = 1; }

// Writes the bound port to `path` atomically (temporary file + rename), so a reader never sees a
// partial number.
void WritePortFile(const std::string& path, int port) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp);
    out << port << "\n";
    if (!out.flush()) throw std::runtime_error("--port-file " + path + ": cannot write " + tmp);
  }
  std::filesystem::rename(tmp, path);
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"riser-server: the riser gRPC service (queue, ensembles, metrics, files)"};
  riser::server::ServerOptions o;
  std::string client_token_file, worker_token_file, port_file;
  std::uint64_t max_result_bytes = o.max_result_bytes;
  app.add_option("--listen", o.listen, "address to listen on (default 127.0.0.1:50051)");
  app.add_option("--data", o.data_dir, "data directory: riser.db, run results, ensemble averages")
      ->required();
  app.add_option("--client-token-file", client_token_file, "tokens of the client role");
  app.add_option("--worker-token-file", worker_token_file, "tokens of the worker role");
  app.add_flag("--insecure-no-auth", o.insecure_no_auth,
               "accept calls without tokens (only with a loopback --listen address)");
  app.add_flag("--insecure-plaintext", o.insecure_plaintext,
               "listen without TLS on a non-loopback --listen address (trusted networks only; "
               "warned at every start)");
  app.add_option("--lease-seconds", o.lease_seconds, "lease time of a run (default 30)")
      ->check(CLI::PositiveNumber);
  app.add_option("--tls-cert", o.tls_cert_file, "PEM certificate chain (TLS, with --tls-key)")
      ->check(CLI::ExistingFile);
  app.add_option("--tls-key", o.tls_key_file, "PEM private key (TLS, with --tls-cert)")
      ->check(CLI::ExistingFile);
  app.add_option("--max-message-bytes", o.max_message_bytes, "largest message accepted")
      ->check(CLI::PositiveNumber);
  app.add_option("--max-result-bytes", max_result_bytes,
                 "largest result or checkpoint file accepted (default 2 GiB)")
      ->check(CLI::PositiveNumber);
  app.add_option("--port-file", port_file,
                 "write the bound port here once the server is ready (for --listen HOST:0)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : 2;
  }
  o.max_result_bytes = max_result_bytes;
  try {
    if (!client_token_file.empty()) {
      o.client_tokens = riser::rpc::ReadTokenFile(client_token_file, "--client-token-file");
    }
    if (!worker_token_file.empty()) {
      o.worker_tokens = riser::rpc::ReadTokenFile(worker_token_file, "--worker-token-file");
    }
  } catch (const std::exception& e) {
    spdlog::error("riser-server: {}", e.what());
    return 2;
  }
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  std::signal(SIGPIPE, SIG_IGN);
  try {
    riser::server::RiserServer server(o);
    spdlog::info("riser-server listening on {} (port {}), data in {}, lease {} s{}{}", o.listen,
                 server.port(), o.data_dir, o.lease_seconds, o.tls_cert_file.empty() ? "" : ", TLS",
                 o.client_tokens.empty() ? ", NO AUTHENTICATION (--insecure-no-auth)" : "");
    if (!port_file.empty()) WritePortFile(port_file, server.port());
    while (!g_stop) std::this_thread::sleep_for(std::chrono::milliseconds(100));
    spdlog::info("riser-server: shutting down");
    server.Shutdown();
  } catch (const riser::server::ServerConfigError& e) {
    spdlog::error("riser-server: {}", e.what());
    return 2;
  } catch (const std::exception& e) {
    spdlog::error("riser-server: {}", e.what());
    return 3;
  }
  return 0;
}
