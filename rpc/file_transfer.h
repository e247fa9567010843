// Files over riser's gRPC streams: SHA-256 of files (OpenSSL), reading a file in chunks for the
// client-streaming uploads, and receiving a stream of FileChunk into a file that appears under its
// final name only once its size and hash have been verified.
#pragma once

#include <grpcpp/grpcpp.h>
#include <grpcpp/support/sync_stream.h>

#include <cstdint>
#include <functional>
#include <stdexcept>
#include <string>
#include <string_view>

#include "riser/v1/service.pb.h"

namespace riser::rpc {

inline constexpr std::size_t kChunkBytes = 1 << 20;  // 1 MiB per streamed message

class FileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Incremental SHA-256, 64 lower-case hex digits at the end.
class Sha256 {
 public:
  Sha256();
  ~Sha256();
  Sha256(const Sha256&) = delete;
  Sha256& operator=(const Sha256&) = delete;
  void Update(std::string_view bytes);
  std::string HexDigest();  // finishes; call once

 private:
  void* ctx_;  // EVP_MD_CTX
};

std::string Sha256Hex(std::string_view bytes);

struct FileDigest {
  std::uint64_t bytes = 0;
  std::string sha256;
};

// Size and SHA-256 of a file; throws FileError naming the path.
FileDigest DigestFile(const std::string& path);

// Calls `chunk` with consecutive pieces of the file of at most kChunkBytes, in order, until the end
// or until `chunk` returns false (returns false then). Throws FileError when the file can't be
// read.
bool ForEachChunk(const std::string& path, const std::function<bool(std::string_view)>& chunk);

// Reads a FileChunk stream into `path`: bytes go to PATH.partial, their offsets must follow each
// other, and the file is renamed to PATH only when the stream ended OK and the size and SHA-256
// equal the total_bytes and sha256 announced by the chunks. On any failure PATH.partial is removed
// and PATH is left as it was.
struct ReceiveResult {
  grpc::Status status;  // the stream's status (OK when the server finished cleanly)
  std::string error;    // non-empty when the transfer itself failed (verification, disk)
  FileDigest digest;    // of the received file
  bool ok() const { return status.ok() && error.empty(); }
};
ReceiveResult ReceiveFile(grpc::ClientReaderInterface<riser::v1::FileChunk>& reader,
                          const std::string& path);

}  // namespace riser::rpc
