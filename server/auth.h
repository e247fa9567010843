// Bearer-token authentication of riser.v1.Riser calls: `authorization: Bearer <token>` metadata,
// checked against the tokens of the client and worker token files (rpc/token_file.h).
//
// Tokens are kept only as SHA-256 digests and a presented token is compared, in constant time
// (CRYPTO_memcmp), with every stored digest without stopping at a match, so neither the timing
// nor the order of the files tells anything about a token.
#pragma once

#include <grpcpp/grpcpp.h>

#include <string>
#include <vector>

namespace riser::server {

enum class Role { kClient, kWorker, kAny };

class Authenticator {
 public:
  // With no tokens at all and allow_anonymous, every call is accepted (--insecure-no-auth).
  Authenticator(const std::vector<std::string>& client_tokens,
                const std::vector<std::string>& worker_tokens, bool allow_anonymous);

  // OK, UNAUTHENTICATED (missing or unknown token) or PERMISSION_DENIED (wrong role) for a call
  // of `rpc` that needs `role`.
  grpc::Status Check(const grpc::ServerContext& context, Role role, const char* rpc) const;

 private:
  struct Entry {
    std::string digest;  // SHA-256 of the token, raw 32 bytes
    bool client = false;
    bool worker = false;
  };
  std::vector<Entry> entries_;
  bool anonymous_ = false;
};

}  // namespace riser::server
