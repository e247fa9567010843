// Bearer tokens for riser's gRPC service, read from token files.
//
// A token file holds one or more tokens, one per line; blank lines and lines starting with '#' are
// ignored, surrounding whitespace is trimmed. The server accepts every token of its client and its
// worker files; a client or worker sends the first token of its file.
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

namespace riser::rpc {

class TokenFileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Every token of the file, in order. Throws TokenFileError naming the flag and the path when the
// file cannot be read or holds no token, or when a token is shorter than 16 characters or contains
// a character outside printable ASCII (tokens travel in an HTTP/2 header).
std::vector<std::string> ReadTokenFile(const std::string& path, const std::string& flag);

// The first token of the file (same rules).
std::string ReadFirstToken(const std::string& path, const std::string& flag);

// The metadata value for a token: "Bearer <token>".
inline std::string BearerValue(const std::string& token) { return "Bearer " + token; }

}  // namespace riser::rpc
