// `riser-server`: hosts the riser.v1.Riser gRPC service. Parses flags and calls the library.
#include <CLI/CLI.hpp>

#include <csignal>
#include <iostream>
#include <thread>

#include "server/riser_service.h"

namespace {
volatile std::sig_atomic_t g_stop = 0;
void OnSignal(int) { g_stop = 1; }
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"riser-server: the riser gRPC service"};
  riser::server::ServerOptions o;
  app.add_option("--listen", o.listen, "address to listen on (default 127.0.0.1:50051)");
  app.add_option("--max-message-bytes", o.max_message_bytes, "largest message accepted")
      ->check(CLI::PositiveNumber);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : 2;
  }
  try {
    riser::server::RiserServer server(o);
    std::cerr << "riser-server listening on " << o.listen << " (port " << server.port() << ")\n";
    std::signal(SIGINT, OnSignal);
    std::signal(SIGTERM, OnSignal);
    while (!g_stop) std::this_thread::sleep_for(std::chrono::milliseconds(100));
    std::cerr << "riser-server: shutting down\n";
    server.Shutdown();
  } catch (const std::exception& e) {
    std::cerr << "riser-server: " << e.what() << "\n";
    return 3;
  }
  return 0;
}
