// Files the server receives and serves: SHA-256 (OpenSSL EVP), staged writes made durable
// (write, fsync, then the caller renames), and reading in chunks.
#pragma once

#include <openssl/evp.h>

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

namespace riser::server {

// Incremental SHA-256; HexDigest() gives 64 lower-case hex digits.
class Sha256 {
 public:
  Sha256();
  ~Sha256();
  Sha256(const Sha256&) = delete;
  Sha256& operator=(const Sha256&) = delete;
  void Update(std::string_view data);
  std::string HexDigest();

 private:
  EVP_MD_CTX* ctx_;
};

std::string Sha256Hex(std::string_view data);
// SHA-256 of a whole file; throws std::runtime_error naming the path when it cannot be read.
std::string Sha256OfFile(const std::string& path);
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
