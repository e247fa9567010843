#include "rpc/file_transfer.h"

#include <openssl/evp.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <vector>

namespace riser::rpc {

Sha256::Sha256() : ctx_(EVP_MD_CTX_new()) {
  if (ctx_ == nullptr ||
      EVP_DigestInit_ex(static_cast<EVP_MD_CTX*>(ctx_), EVP_sha256(), nullptr) != 1) {
    throw FileError("SHA-256: OpenSSL could not initialise a digest");
  }
}

Sha256::~Sha256() { EVP_MD_CTX_free(static_cast<EVP_MD_CTX*>(ctx_)); }

void Sha256::Update(std::string_view bytes) {
  EVP_DigestUpdate(static_cast<EVP_MD_CTX*>(ctx_), bytes.data(), bytes.size());
}

std::string Sha256::HexDigest() {
  unsigned char md[EVP_MAX_MD_SIZE];
  unsigned int len = 0;
  EVP_DigestFinal_ex(static_cast<EVP_MD_CTX*>(ctx_), md, &len);
  static const char* kHex = "0123456789abcdef";
  std::string out;
  out.reserve(2 * len);
  for (unsigned int k = 0; k < len; ++k) {
    out += kHex[md[k] >> 4];
    out += kHex[md[k] & 15];
  }
  return out;
}

std::string Sha256Hex(std::string_view bytes) {
  Sha256 h;
  h.Update(bytes);
  return h.HexDigest();
}

bool ForEachChunk(const std::string& path, const std::function<bool(std::string_view)>& chunk) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw FileError(path + ": cannot read the file");
  std::vector<char> buf(kChunkBytes);
  while (in) {
    in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    const auto got = static_cast<std::size_t>(in.gcount());
    if (got == 0) break;
    if (!chunk(std::string_view(buf.data(), got))) return false;
  }
  if (in.bad()) throw FileError(path + ": read error");
  return true;
}

FileDigest DigestFile(const std::string& path) {
  FileDigest d;
  Sha256 h;
  ForEachChunk(path, [&](std::string_view bytes) {
    h.Update(bytes);
    d.bytes += bytes.size();
    return true;
  });
  d.sha256 = h.HexDigest();
  return d;
}

ReceiveResult ReceiveFile(grpc::ClientReaderInterface<riser::v1::FileChunk>& reader,
                          const std::string& path) {
  ReceiveResult r;
  const std::string partial = path + ".partial";
  std::ofstream out(partial, std::ios::binary | std::ios::trunc);
  if (!out) {
    r.error = partial + ": cannot create the file";
    reader.Finish();
    return r;
  }
  Sha256 h;
  riser::v1::FileChunk chunk;
  std::uint64_t expected_total = 0;
  std::string expected_sha;
  bool announced = false;
  while (reader.Read(&chunk)) {
    if (!r.error.empty()) continue;  // drain the stream after a failure
    if (chunk.offset() != r.digest.bytes) {
      r.error = "chunk at offset " + std::to_string(chunk.offset()) + " but " +
                std::to_string(r.digest.bytes) + " bytes received so far";
      continue;
    }
    if (!announced) {
      expected_total = chunk.total_bytes();
      expected_sha = chunk.sha256();
      announced = true;
    }
    out.write(chunk.data().data(), static_cast<std::streamsize>(chunk.data().size()));
    h.Update(chunk.data());
    r.digest.bytes += chunk.data().size();
  }
  r.status = reader.Finish();
  out.close();
  r.digest.sha256 = h.HexDigest();
  if (r.error.empty() && !out) r.error = partial + ": write error (disk full?)";
  if (r.status.ok() && r.error.empty()) {
    if (!announced && r.digest.bytes > 0) r.error = "the stream announced no size and hash";
    if (announced && r.digest.bytes != expected_total) {
      r.error = "received " + std::to_string(r.digest.bytes) + " bytes, the server announced " +
                std::to_string(expected_total);
    } else if (announced && !expected_sha.empty() && r.digest.sha256 != expected_sha) {
      r.error = "SHA-256 " + r.digest.sha256 + " of the received bytes differs from the server's " +
                expected_sha;
    }
  }
  std::error_code ec;
  if (!r.ok()) {
    std::filesystem::remove(partial, ec);
    return r;
  }
  std::filesystem::rename(partial, path, ec);
  if (ec) {
    r.error = "rename " + partial + " -> " + path + ": " + ec.message();
    std::filesystem::remove(partial, ec);
  }
  return r;
}

}  // namespace riser::rpc
