#include "client/connection.h"

#include <algorithm>
#include <cstdlib>
#include <exception>
#include <ostream>
#include <utility>

#include "client/command.h"
#include "rpc/token_file.h"

namespace riser::client {
namespace v1 = riser::v1;

void AddConnectionFlags(CLI::App* cmd, ConnectionFlags& c, bool csv) {
  cmd->add_option("--server", c.server,
                  "server address host:port (default $RISER_SERVER, else 127.0.0.1:50051)")
      ->group("Connection");
  cmd->add_option("--token-file", c.token_file, "file holding the client token")
      ->group("Connection");
  cmd->add_option("--token", c.token,
                  "the client token (default $RISER_TOKEN or the file "
                  "$RISER_TOKEN_FILE)")
      ->group("Connection");
  cmd->add_option("--tls-ca", c.tls_ca, "PEM root certificates: connect with TLS")
      ->group("Connection");
  cmd->add_flag("--insecure-plaintext", c.insecure_plaintext,
                "send the token without TLS to a server that is not on loopback (trusted "
                "networks only)")
      ->group("Connection");
  cmd->add_option("--timeout", c.timeout_s, "seconds to wait for each call (default 30)")
      ->group("Connection")
      ->check(CLI::PositiveNumber);
  auto* json = cmd->add_flag("--json", c.json, "machine-readable output (protobuf JSON)");
  if (csv) cmd->add_flag("--csv", c.csv, "the table as CSV")->excludes(json);
}

namespace {

// The token from the flags or the environment; throws where a token file cannot be read.
// Empty: none was given.
std::string TokenFrom(const ConnectionFlags& c) {
  if (!c.token.empty()) return c.token;
  if (!c.token_file.empty()) return rpc::ReadFirstToken(c.token_file, "--token-file");
  if (const char* t = std::getenv("RISER_TOKEN"); t != nullptr && *t != '\0') return t;
  if (const char* f = std::getenv("RISER_TOKEN_FILE"); f != nullptr && *f != '\0') {
    return rpc::ReadFirstToken(f, "RISER_TOKEN_FILE");
  }
  return "";
}

bool PrintableAscii(const std::string& s) {
  return std::all_of(s.begin(), s.end(), [](char ch) { return ch >= 0x21 && ch <= 0x7e; });
}

}  // namespace

Resolved Connect(const ConnectionFlags& c, std::ostream& err) {
  Resolved r;
  rpc::ChannelConfig config;
  config.address = c.server;
  if (config.address.empty()) {
    const char* env = std::getenv("RISER_SERVER");
    config.address = env != nullptr && *env != '\0' ? env : kDefaultServer;
  }
  try {
    config.token = TokenFrom(c);
    if (config.token.empty()) {
      err << "riser: no client token: give --token-file FILE or --token TOKEN, or set RISER_TOKEN "
             "or RISER_TOKEN_FILE\n";
      r.exit_code = kExitBadInput;
      return r;
    }
    if (!PrintableAscii(config.token)) {
      err << "riser: the token contains a character outside printable ASCII\n";
      r.exit_code = kExitBadInput;
      return r;
    }
    config.tls_ca_path = c.tls_ca;
    config.insecure_plaintext = c.insecure_plaintext;
    r.conn = std::make_unique<rpc::Connection>(config);
    if (rpc::SendsTokenInPlaintextOffLoopback(config)) {
      err << "riser: warning: sending the token in plaintext to " << config.address
          << " (--insecure-plaintext)\n";
    }
  } catch (const std::exception& e) {
    err << "riser: " << e.what() << "\n";
    r.exit_code = kExitBadInput;
  }
  return r;
}

std::chrono::milliseconds Timeout(const ConnectionFlags& c) {
  return std::chrono::milliseconds(static_cast<long>(std::max(0.0, c.timeout_s) * 1000));
}

int RpcFailed(const std::string& rpc, const grpc::Status& s, const rpc::Connection& conn,
              std::ostream& err) {
  err << rpc::FormatRpcError(rpc, s, conn.config().address) << "\n";
  return rpc::ExitCodeForStatus(s);
}

grpc::Status ListAllRuns(const rpc::Connection& conn, const ConnectionFlags& c,
                         v1::ListRunsRequest req, v1::ListRunsResponse* all) {
  req.set_page_size(1000);
  while (true) {
    v1::ListRunsResponse page;
    auto ctx = conn.Context(Timeout(c));
    const grpc::Status s = conn.stub().ListRuns(ctx.get(), req, &page);
    if (!s.ok()) return s;
    for (auto& r : *page.mutable_runs()) *all->add_runs() = std::move(r);
    if (page.next_page_token().empty()) return grpc::Status::OK;
    req.set_page_token(page.next_page_token());
  }
}

}  // namespace riser::client
