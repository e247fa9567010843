#include "rpc/channel.h"

#include <arpa/inet.h>
#include <netinet/in.h>

#include <algorithm>
#include <cctype>
#include <fstream>
#include <sstream>

namespace riser::rpc {

namespace {

// One "host:port", "[v6]:port" or bare IPv6 literal: whether its host is loopback.
bool HostPortIsLoopback(const std::string& hostport) {
  std::string host;
  if (!hostport.empty() && hostport[0] == '[') {
    const auto close = hostport.find(']');
    if (close == std::string::npos) return false;
    const std::string rest = hostport.substr(close + 1);
    if (!rest.empty() && rest[0] != ':') return false;
    host = hostport.substr(1, close - 1);
  } else if (std::count(hostport.begin(), hostport.end(), ':') > 1) {
    host = hostport;  // an IPv6 literal without brackets and port
  } else {
    host = hostport.substr(0, hostport.find(':'));
  }
  std::string lower = host;
  std::transform(lower.begin(), lower.end(), lower.begin(),
                 [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
  if (lower == "localhost") return true;
  in_addr v4{};
  if (inet_pton(AF_INET, host.c_str(), &v4) == 1) return (ntohl(v4.s_addr) >> 24) == 127;
  in6_addr v6{};
  if (inet_pton(AF_INET6, host.c_str(), &v6) == 1) return IN6_IS_ADDR_LOOPBACK(&v6) != 0;
  return false;  // a name other than localhost (never resolved), 0.0.0.0, an empty host
}

bool StartsWith(const std::string& s, const char* prefix) { return s.rfind(prefix, 0) == 0; }

}  // namespace

bool IsLoopbackAddress(const std::string& address) {
  if (StartsWith(address, "unix:") || StartsWith(address, "unix-abstract:")) return true;
  std::string a = address;
  if (StartsWith(a, "ipv4:") || StartsWith(a, "ipv6:")) {
    a = a.substr(5);
    if (a.empty()) return false;
    std::size_t start = 0;
    while (true) {  // a comma-separated list: every address must be loopback
      const std::size_t comma = a.find(',', start);
      if (!HostPortIsLoopback(a.substr(start, comma - start))) return false;
      if (comma == std::string::npos) return true;
      start = comma + 1;
    }
  }
  if (StartsWith(a, "dns:")) {
    a = a.substr(4);
    if (StartsWith(a, "//")) {  // dns://[authority]/host:port
      const auto slash = a.find('/', 2);
      if (slash == std::string::npos) return false;
      a = a.substr(slash + 1);
    }
  }
  return HostPortIsLoopback(a);
}

bool SendsTokenInPlaintextOffLoopback(const ChannelConfig& config) {
  return !config.token.empty() && config.tls_ca_path.empty() && !IsLoopbackAddress(config.address);
}

const char* const kRetryServiceConfig = R"json({
  "methodConfig": [{
    "name": [
      {"service": "riser.v1.Riser", "method": "ValidateCase"},
      {"service": "riser.v1.Riser", "method": "SubmitEnsemble"},
      {"service": "riser.v1.Riser", "method": "GetRun"},
      {"service": "riser.v1.Riser", "method": "GetEnsemble"},
      {"service": "riser.v1.Riser", "method": "ListRuns"},
      {"service": "riser.v1.Riser", "method": "CancelRun"},
      {"service": "riser.v1.Riser", "method": "CancelEnsemble"},
      {"service": "riser.v1.Riser", "method": "QueryMetrics"},
      {"service": "riser.v1.Riser", "method": "GetEnsembleStats"},
      {"service": "riser.v1.Riser", "method": "DownloadResult"},
      {"service": "riser.v1.Riser", "method": "Heartbeat"},
      {"service": "riser.v1.Riser", "method": "DownloadCheckpoint"}
    ],
    "retryPolicy": {
      "maxAttempts": 5,
      "initialBackoff": "0.2s",
      "maxBackoff": "2s",
      "backoffMultiplier": 2,
      "retryableStatusCodes": ["UNAVAILABLE"]
    }
  }]
})json";

Connection::Connection(ChannelConfig config) : config_(std::move(config)) {
  if (SendsTokenInPlaintextOffLoopback(config_) && !config_.insecure_plaintext) {
    throw ChannelError("--server " + config_.address +
                       ": refused to send the token in plaintext: without --tls-ca only a "
                       "loopback address (127.0.0.0/8, ::1, localhost, unix socket) is trusted; "
                       "give --tls-ca to connect with TLS, or --insecure-plaintext on a trusted "
                       "network");
  }
  std::shared_ptr<grpc::ChannelCredentials> creds;
  if (config_.tls_ca_path.empty()) {
    creds = grpc::InsecureChannelCredentials();
  } else {
    std::ifstream in(config_.tls_ca_path, std::ios::binary);
    if (!in) throw ChannelError("--tls-ca " + config_.tls_ca_path + ": cannot read the file");
    std::ostringstream pem;
    pem << in.rdbuf();
    if (pem.str().find("-----BEGIN CERTIFICATE-----") == std::string::npos) {
      throw ChannelError("--tls-ca " + config_.tls_ca_path +
                         ": holds no PEM certificate (expected -----BEGIN CERTIFICATE-----)");
    }
    grpc::SslCredentialsOptions ssl;
    ssl.pem_root_certs = pem.str();
    creds = grpc::SslCredentials(ssl);
  }
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(config_.max_message_bytes);
  args.SetMaxSendMessageSize(config_.max_message_bytes);
  if (!config_.tls_server_name.empty()) args.SetSslTargetNameOverride(config_.tls_server_name);
  // Reconnect quickly after a server restart (the default backoff grows to two minutes).
  args.SetInt(GRPC_ARG_INITIAL_RECONNECT_BACKOFF_MS, 200);
  args.SetInt(GRPC_ARG_MIN_RECONNECT_BACKOFF_MS, 200);
  args.SetInt(GRPC_ARG_MAX_RECONNECT_BACKOFF_MS, 2000);
  // Calls that are safe to repeat are retried by gRPC itself when the server cannot be reached
  // (UNAVAILABLE: a server restarting, a connection refused or a handshake cut short on a loaded
  // machine): 5 attempts, 0.2 s doubling to 2 s between them, about 3 s in all, always within the
  // call's own deadline. SubmitEnsemble is among them because the CLI always sends an idempotency
  // key; LeaseRun, UploadResult, FailRun and ReleaseRun are not (the worker retries those itself,
  // knowing their outcome).
  args.SetServiceConfigJSON(kRetryServiceConfig);
  channel_ = grpc::CreateCustomChannel(config_.address, creds, args);
  stub_ = riser::v1::Riser::NewStub(channel_);
}

std::unique_ptr<grpc::ClientContext> Connection::Context(std::chrono::milliseconds timeout) const {
  auto context = std::make_unique<grpc::ClientContext>();
  if (!config_.token.empty()) AddBearer(*context, config_.token);
  if (timeout.count() > 0) context->set_deadline(std::chrono::system_clock::now() + timeout);
  return context;
}

void AddBearer(grpc::ClientContext& context, const std::string& token) {
  context.AddMetadata("authorization", "Bearer " + token);
}

std::string StatusCodeName(grpc::StatusCode code) {
  switch (code) {
    case grpc::StatusCode::OK:
      return "OK";
    case grpc::StatusCode::CANCELLED:
      return "CANCELLED";
    case grpc::StatusCode::UNKNOWN:
      return "UNKNOWN";
    case grpc::StatusCode::INVALID_ARGUMENT:
      return "INVALID_ARGUMENT";
    case grpc::StatusCode::DEADLINE_EXCEEDED:
      return "DEADLINE_EXCEEDED";
    case grpc::StatusCode::NOT_FOUND:
      return "NOT_FOUND";
    case grpc::StatusCode::ALREADY_EXISTS:
      return "ALREADY_EXISTS";
    case grpc::StatusCode::PERMISSION_DENIED:
      return "PERMISSION_DENIED";
    case grpc::StatusCode::RESOURCE_EXHAUSTED:
      return "RESOURCE_EXHAUSTED";
    case grpc::StatusCode::FAILED_PRECONDITION:
      return "FAILED_PRECONDITION";
    case grpc::StatusCode::ABORTED:
      return "ABORTED";
    case grpc::StatusCode::OUT_OF_RANGE:
      return "OUT_OF_RANGE";
    case grpc::StatusCode::UNIMPLEMENTED:
      return "UNIMPLEMENTED";
    case grpc::StatusCode::INTERNAL:
      return "INTERNAL";
    case grpc::StatusCode::UNAVAILABLE:
      return "UNAVAILABLE";
    case grpc::StatusCode::DATA_LOSS:
      return "DATA_LOSS";
    case grpc::StatusCode::UNAUTHENTICATED:
      return "UNAUTHENTICATED";
    default:
      return "CODE_" + std::to_string(static_cast<int>(code));
  }
}

int ExitCodeForStatus(const grpc::Status& status) {
  switch (status.error_code()) {
    case grpc::StatusCode::OK:
      return 0;
    case grpc::StatusCode::INVALID_ARGUMENT:
    case grpc::StatusCode::NOT_FOUND:
    case grpc::StatusCode::FAILED_PRECONDITION:
    case grpc::StatusCode::PERMISSION_DENIED:
    case grpc::StatusCode::UNAUTHENTICATED:
    case grpc::StatusCode::ALREADY_EXISTS:
    case grpc::StatusCode::OUT_OF_RANGE:
      return 2;
    default:
      return 3;
  }
}

std::string FormatRpcError(const std::string& rpc, const grpc::Status& status,
                           const std::string& address, const std::string& program) {
  std::string out = program.empty() ? "" : program + ": ";
  out += rpc + ": " + StatusCodeName(status.error_code()) + ": ";
  std::string message = status.error_message();
  if (message.empty()) message = "(no message)";
  out += message;
  if (status.error_code() == grpc::StatusCode::UNAVAILABLE && !address.empty() &&
      message.find(address) == std::string::npos) {
    out += " (server " + address + ")";
  }
  return out;
}

bool IsTransient(const grpc::Status& status) {
  switch (status.error_code()) {
    case grpc::StatusCode::UNAVAILABLE:
    case grpc::StatusCode::DEADLINE_EXCEEDED:
    case grpc::StatusCode::CANCELLED:
    case grpc::StatusCode::UNKNOWN:
    case grpc::StatusCode::INTERNAL:
    case grpc::StatusCode::RESOURCE_EXHAUSTED:
    case grpc::StatusCode::ABORTED:
      return true;
    default:
      return false;
  }
}

}  // namespace riser::rpc
