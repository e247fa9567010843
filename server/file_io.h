// Files the server receives: staged writes made durable (write, fsync, then the caller renames),
// and the check of announced SHA-256 digests.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include "rpc/file_transfer.h"

namespace riser::server {

// SHA-256 is rpc/file_transfer.h's (the same OpenSSL EVP code the workers and the CLI use).
using rpc::Sha256;
using rpc::Sha256Hex;

// True for 64 lower-case hex digits.
bool IsSha256Hex(const std::string& s);

// A file being written: created (truncated) at `path`; Close() fsyncs and closes; without Close()
// the destructor removes the file (an aborted transfer leaves nothing behind).
class StagingFile {
 public:
  explicit StagingFile(std::string path);
  ~StagingFile();
  StagingFile(const StagingFile&) = delete;
  StagingFile& operator=(const StagingFile&) = delete;
  void Write(std::string_view data);  // throws std::runtime_error on a write error
  void Close();                       // fsync + close; the file stays
  void Keep() { keep_ = true; }       // after Close(): do not remove on destruction
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  int fd_ = -1;
  bool keep_ = false;
};

}  // namespace riser::server
