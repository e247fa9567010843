// The client side of riser_rpc: status codes to exit codes and messages, SHA-256 of bytes and
// files, chunked reads.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "rpc/channel.h"
#include "rpc/file_transfer.h"

namespace riser::rpc {
namespace {

TEST(RpcClient, StatusCodesMapToTheCliExitCodes) {
  using grpc::StatusCode;
  EXPECT_EQ(ExitCodeForStatus(grpc::Status::OK), 0);
  for (StatusCode c :
       {StatusCode::INVALID_ARGUMENT, StatusCode::NOT_FOUND, StatusCode::FAILED_PRECONDITION,
        StatusCode::PERMISSION_DENIED, StatusCode::UNAUTHENTICATED}) {
    EXPECT_EQ(ExitCodeForStatus(grpc::Status(c, "x")), 2) << StatusCodeName(c);
  }
  for (StatusCode c : {StatusCode::UNAVAILABLE, StatusCode::DEADLINE_EXCEEDED, StatusCode::INTERNAL,
                       StatusCode::UNKNOWN, StatusCode::DATA_LOSS}) {
    EXPECT_EQ(ExitCodeForStatus(grpc::Status(c, "x")), 3) << StatusCodeName(c);
  }
  EXPECT_EQ(FormatRpcError("GetRun", grpc::Status(StatusCode::NOT_FOUND, "no run run-9")),
            "riser: GetRun: NOT_FOUND: no run run-9");
  EXPECT_EQ(FormatRpcError("GetRun", grpc::Status(StatusCode::UNAVAILABLE, "connect failed"),
                           "127.0.0.1:1"),
            "riser: GetRun: UNAVAILABLE: connect failed (server 127.0.0.1:1)");
  EXPECT_TRUE(IsTransient(grpc::Status(StatusCode::UNAVAILABLE, "")));
  EXPECT_FALSE(IsTransient(grpc::Status(StatusCode::FAILED_PRECONDITION, "")));
}

TEST(RpcClient, Sha256OfBytesAndOfAFileInChunks) {
  EXPECT_EQ(Sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(Sha256Hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  const auto path = std::filesystem::temp_directory_path() / "riser_rpc_client_test.bin";
  std::string bytes(kChunkBytes * 2 + 12345, '\0');
  for (std::size_t k = 0; k < bytes.size(); ++k) bytes[k] = static_cast<char>(k * 31 + 7);
  std::ofstream(path, std::ios::binary) << bytes;
  const FileDigest d = DigestFile(path.string());
  EXPECT_EQ(d.bytes, bytes.size());
  EXPECT_EQ(d.sha256, Sha256Hex(bytes));
  std::string back;
  int chunks = 0;
  EXPECT_TRUE(ForEachChunk(path.string(), [&](std::string_view c) {
    EXPECT_LE(c.size(), kChunkBytes);
    back.append(c);
    ++chunks;
    return true;
  }));
  EXPECT_EQ(chunks, 3);
  EXPECT_EQ(back, bytes);
  EXPECT_THROW(DigestFile("/nonexistent/riser"), FileError);
  std::filesystem::remove(path);
}

TEST(RpcClient, AConnectionNeedsAReadableCaFile) {
  ChannelConfig c;
  c.address = "127.0.0.1:1";
  c.tls_ca_path = "/nonexistent/ca.pem";
  EXPECT_THROW(Connection{c}, ChannelError);
  c.tls_ca_path.clear();
  c.token = "tok-0123456789abcdef";
  Connection conn(c);
  EXPECT_NE(conn.Context(), nullptr);
}

}  // namespace
}  // namespace riser::rpc
