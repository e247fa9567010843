// The flags every service command shares (server address, client token, TLS, timeout, --json and
// --csv), the connection they resolve to, and the calls more than one command makes.
#pragma once

#include <CLI/CLI.hpp>

#include <chrono>
#include <iosfwd>
#include <memory>
#include <string>

#include "rpc/channel.h"

namespace riser::client {

inline constexpr const char* kDefaultServer = "127.0.0.1:50051";

struct ConnectionFlags {
  std::string server;
  std::string token;
  std::string token_file;
  std::string tls_ca;
  bool insecure_plaintext = false;  // allow the token in plaintext to a non-loopback server
  double timeout_s = 30;
  bool json = false;
  bool csv = false;
};

// Adds --server, --token-file, --token, --tls-ca, --insecure-plaintext, --timeout (group
// "Connection") and --json to
// `cmd`, and --csv (excluding --json) when `csv`.
void AddConnectionFlags(CLI::App* cmd, ConnectionFlags& c, bool csv);

// A connection resolved from the flags and the environment, or the exit code of why not.
struct Resolved {
  std::unique_ptr<rpc::Connection> conn;
  int exit_code = 0;
};

// The address is --server, else $RISER_SERVER, else kDefaultServer; the token is --token, else
// the first of --token-file, else $RISER_TOKEN, else the first of $RISER_TOKEN_FILE. No token, a
// token outside printable ASCII or an unreadable file: a message on `err` and exit code 2. Without
// --tls-ca a server address that is not loopback is refused (exit code 2) unless
// --insecure-plaintext is given; then a warning goes to `err`.
Resolved Connect(const ConnectionFlags& c, std::ostream& err);

// --timeout as the deadline of one call.
std::chrono::milliseconds Timeout(const ConnectionFlags& c);

// Writes the failed call's message to `err`; returns its exit code (rpc::ExitCodeForStatus).
int RpcFailed(const std::string& rpc, const grpc::Status& s, const rpc::Connection& conn,
              std::ostream& err);

// Every page of ListRuns for `req`, appended to `all`.
grpc::Status ListAllRuns(const rpc::Connection& conn, const ConnectionFlags& c,
                         riser::v1::ListRunsRequest req, riser::v1::ListRunsResponse* all);

}  // namespace riser::client
