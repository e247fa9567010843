// Client side of riser's gRPC service: a channel to the server (plaintext or TLS, with message size
// limits), client contexts that carry the bearer token, and the mapping of a call's status to the
// CLI's exit codes and one-line error messages. Shared by the `riser` CLI and `riser-worker`.
#pragma once

#include <grpcpp/grpcpp.h>

#include <chrono>
#include <memory>
#include <stdexcept>
#include <string>

#include "riser/v1/service.grpc.pb.h"

namespace riser::rpc {

inline constexpr int kDefaultMaxMessageBytes = 64 << 20;  // 64 MiB, as the server's default

// The channel's service config: a gRPC retry policy on UNAVAILABLE for the calls that are safe to
// repeat (reads, cancels, heartbeats, and SubmitEnsemble, which the CLI always sends with an
// idempotency key).
extern const char* const kRetryServiceConfig;

struct ChannelConfig {
  std::string address;          // host:port
  std::string token;            // sent as `authorization: Bearer <token>` on every call
  std::string tls_ca_path;      // PEM root certificates; empty: plaintext (loopback, trusted nets)
  std::string tls_server_name;  // optional: the name the server's certificate is checked against
  int max_message_bytes = kDefaultMaxMessageBytes;  // largest message sent or received
  // Send the token over plaintext to a non-loopback address (`--insecure-plaintext`: a trusted
  // network only). Without it such a connection is refused.
  bool insecure_plaintext = false;
};

// True for the addresses that never leave the machine: a literal IPv4 address in 127.0.0.0/8, the
// IPv6 address ::1, the name "localhost" and unix sockets ("unix:", "unix-abstract:"). The address
// is a gRPC target or listen address: "host:port", "[v6]:port", optionally after "dns:///",
// "ipv4:" or "ipv6:" (every address of an "ipv4:a,b" list must be loopback). A name is never
// resolved, so "127.example.com" is not loopback; neither is "0.0.0.0" nor an empty host.
bool IsLoopbackAddress(const std::string& address);

// True when a connection with `config` would send its token in plaintext to an address that is not
// loopback (no TLS CA, a token, IsLoopbackAddress false), whether or not insecure_plaintext allows
// it. Callers warn when it does.
bool SendsTokenInPlaintextOffLoopback(const ChannelConfig& config);

class ChannelError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A channel and a stub of riser.v1.Riser. Cheap to keep for the process's lifetime; thread-safe
// (any thread may make calls with its own context).
class Connection {
 public:
  // Throws ChannelError when the CA file cannot be read, and when the token would go in plaintext
  // to a non-loopback address without insecure_plaintext (SendsTokenInPlaintextOffLoopback).
  explicit Connection(ChannelConfig config);

  riser::v1::Riser::Stub& stub() const { return *stub_; }
  const std::shared_ptr<grpc::Channel>& channel() const { return channel_; }
  const ChannelConfig& config() const { return config_; }

  // A context with the bearer token; `timeout` > 0 sets the call's deadline from now.
  std::unique_ptr<grpc::ClientContext> Context(
      std::chrono::milliseconds timeout = std::chrono::milliseconds(0)) const;

 private:
  ChannelConfig config_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<riser::v1::Riser::Stub> stub_;
};

// Adds `authorization: Bearer <token>` to a context (the token must be non-empty).
void AddBearer(grpc::ClientContext& context, const std::string& token);

// "INVALID_ARGUMENT", "UNAVAILABLE", ... (the canonical names of the gRPC status codes).
std::string StatusCodeName(grpc::StatusCode code);

// Exit code for a failed call: 2 for bad input (INVALID_ARGUMENT, NOT_FOUND, FAILED_PRECONDITION,
// PERMISSION_DENIED, UNAUTHENTICATED, ALREADY_EXISTS, OUT_OF_RANGE), 3 for everything else
// (UNAVAILABLE, DEADLINE_EXCEEDED, INTERNAL, ...); 0 for OK.
int ExitCodeForStatus(const grpc::Status& status);

// "<program>: <rpc>: <CODE>: <message>" (no "<program>: " when program is empty; the message as the
// server sent it, which may span several lines, e.g. every violation of an invalid case). For
// UNAVAILABLE it names the address.
std::string FormatRpcError(const std::string& rpc, const grpc::Status& status,
                           const std::string& address = "", const std::string& program = "riser");

// True for the codes that mean the server could not be reached or did not answer in time, where a
// worker retries after a pause (UNAVAILABLE, DEADLINE_EXCEEDED, and the connection-level
// CANCELLED/UNKNOWN/INTERNAL that a server killed mid-call produces).
bool IsTransient(const grpc::Status& status);

}  // namespace riser::rpc
