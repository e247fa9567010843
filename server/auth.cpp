#include "server/auth.h"

#include <openssl/crypto.h>
#include <openssl/sha.h>

namespace riser::server {

namespace {
std::string Digest(std::string_view token) {
  unsigned char d[SHA256_DIGEST_LENGTH];
  SHA256(reinterpret_cast<const unsigned char*>(token.data()), token.size(), d);
  return std::string(reinterpret_cast<const char*>(d), sizeof d);
}
}  // namespace

Authenticator::Authenticator(const std::vector<std::string>& client_tokens,
                             const std::vector<std::string>& worker_tokens, bool allow_anonymous)
    : anonymous_(allow_anonymous && client_tokens.empty() && worker_tokens.empty()) {
  auto add = [&](const std::string& token, bool client) {
    const std::string d = Digest(token);
    for (auto& e : entries_) {
      if (e.digest == d) {
        (client ? e.client : e.worker) = true;
        return;
      }
    }
    entries_.push_back({d, client, !client});
  };
  for (const auto& t : client_tokens) add(t, true);
  for (const auto& t : worker_tokens) add(t, false);
}

grpc::Status Authenticator::Check(const grpc::ServerContext& context, Role role,
                                  const char* rpc) const {
  if (anonymous_) return grpc::Status::OK;
  const auto& md = context.client_metadata();
  const auto it = md.find("authorization");
  if (it == md.end()) {
    return grpc::Status(grpc::StatusCode::UNAUTHENTICATED,
                        std::string(rpc) +
                            ": missing metadata 'authorization: Bearer <token>' (give the token "
                            "file's token)");
  }
  const std::string_view value(it->second.data(), it->second.size());
  constexpr std::string_view kScheme = "Bearer ";
  if (value.size() <= kScheme.size() || value.substr(0, kScheme.size()) != kScheme) {
    return grpc::Status(grpc::StatusCode::UNAUTHENTICATED,
                        std::string(rpc) + ": authorization metadata must be 'Bearer <token>'");
  }
  const std::string d = Digest(value.substr(kScheme.size()));
  // Every entry is compared; no early exit on a match.
  int client = 0, worker = 0;
  for (const auto& e : entries_) {
    const int match = CRYPTO_memcmp(e.digest.data(), d.data(), d.size()) == 0 ? 1 : 0;
    client |= match & (e.client ? 1 : 0);
    worker |= match & (e.worker ? 1 : 0);
  }
  if (!client && !worker) {
    return grpc::Status(grpc::StatusCode::UNAUTHENTICATED,
                        std::string(rpc) + ": unknown token (not in the server's token files)");
  }
  if (role == Role::kClient && !client) {
    return grpc::Status(
        grpc::StatusCode::PERMISSION_DENIED,
        std::string(rpc) + ": a worker token cannot call this; it needs a client token");
  }
  if (role == Role::kWorker && !worker) {
    return grpc::Status(
        grpc::StatusCode::PERMISSION_DENIED,
        std::string(rpc) + ": a client token cannot call this; it needs a worker token");
  }
  return grpc::Status::OK;
}

}  // namespace riser::server
