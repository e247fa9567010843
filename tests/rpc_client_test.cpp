// The client side of riser_rpc: status codes to exit codes and messages, SHA-256 of bytes and
// files, chunked reads.
#include <gtest/gtest.h>

#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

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

// Only literal loopback addresses count: 127.0.0.0/8, ::1, "localhost" and unix sockets; a name
// that merely starts with "127." would be resolved by DNS to anything.
TEST(RpcClient, LoopbackAddressesAreLiteralOnly) {
  for (const char* a : {"127.0.0.1:50051", "127.1.2.3:1", "127.255.255.255:9", "localhost:50051",
                        "LocalHost:1", "[::1]:50051", "::1", "unix:/tmp/riser.sock",
                        "unix-abstract:riser", "ipv4:127.0.0.1:5", "ipv4:127.0.0.1:5,127.0.0.2:6",
                        "ipv6:[::1]:5", "dns:///localhost:50051", "dns://8.8.8.8/127.0.0.1:7"}) {
    EXPECT_TRUE(IsLoopbackAddress(a)) << a;
  }
  for (const char* a :
       {"127.example.com:50051", "127.0.0.1.example.com:1", "localhost.example.com:1",
        "0.0.0.0:50051", "10.0.0.1:50051", "128.0.0.1:1", "[::]:50051", "[::2]:1", ":50051", "",
        "ipv4:127.0.0.1:5,10.0.0.1:6", "ipv4:", "dns:///127.example.com:1", "[::1", "[::1]x",
        "server.internal:50051", "127.1:50051"}) {
    EXPECT_FALSE(IsLoopbackAddress(a)) << a;
  }
}

// The token is never sent in plaintext off loopback unless the caller says so: without TLS, a
// non-loopback address is refused with the flag, the address and the rule in the message.
TEST(RpcClient, TokenInPlaintextOffLoopbackIsRefusedUnlessAllowed) {
  ChannelConfig c;
  c.address = "10.0.0.1:50051";
  c.token = "tok-0123456789abcdef";
  EXPECT_TRUE(SendsTokenInPlaintextOffLoopback(c));
  try {
    Connection conn(c);
    FAIL() << "a token must not go in plaintext to " << c.address;
  } catch (const ChannelError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("--server 10.0.0.1:50051"), std::string::npos) << m;
    EXPECT_NE(m.find("loopback"), std::string::npos) << m;
    EXPECT_NE(m.find("--tls-ca"), std::string::npos) << m;
    EXPECT_NE(m.find("--insecure-plaintext"), std::string::npos) << m;
  }
  c.address = "127.example.com:50051";
  EXPECT_THROW(Connection{c}, ChannelError);
  c.insecure_plaintext = true;
  EXPECT_NO_THROW(Connection{c});  // allowed by the caller (the CLI and the worker then warn)
  c.insecure_plaintext = false;
  c.address = "127.0.0.1:50051";
  EXPECT_FALSE(SendsTokenInPlaintextOffLoopback(c));
  EXPECT_NO_THROW(Connection{c});
  c.address = "10.0.0.1:50051";
  c.token.clear();  // no secret to leak
  EXPECT_FALSE(SendsTokenInPlaintextOffLoopback(c));
  EXPECT_NO_THROW(Connection{c});
}

// A free loopback port, as the kernel hands out for port 0 (closed again before use).
int FreeLoopbackPort() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
  socklen_t len = sizeof a;
  getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  close(fd);
  return ntohs(a.sin_port);
}

class EchoRunService final : public riser::v1::Riser::Service {
  grpc::Status GetRun(grpc::ServerContext*, const riser::v1::GetRunRequest* req,
                      riser::v1::Run* run) override {
    run->set_run_id(req->run_id());
    return grpc::Status::OK;
  }
};

// The channel's retry policy (kRetryServiceConfig): a read made while the server is down
// (restarting) succeeds once the server is back within the policy's ~3 s of back-off, instead of
// failing at once; a call outside the policy (LeaseRun, not safe to repeat blindly) still fails
// fast.
TEST(RpcClient, ReadsRetryUnavailableUntilTheServerIsBack) {
  const int port = FreeLoopbackPort();
  ASSERT_GT(port, 0);
  ChannelConfig c;
  c.address = "127.0.0.1:" + std::to_string(port);
  Connection conn(c);

  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  {
    riser::v1::LeaseRunRequest req;
    riser::v1::LeaseRunResponse resp;
    auto ctx = conn.Context(std::chrono::milliseconds(10000));
    const grpc::Status s = conn.stub().LeaseRun(ctx.get(), req, &resp);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::UNAVAILABLE) << s.error_message();
  }
  // No retry: it fails within the first connection attempt, far below the 10 s deadline.
  EXPECT_LT(std::chrono::duration<double>(Clock::now() - t0).count(), 2.0);

  EchoRunService service;
  std::unique_ptr<grpc::Server> server;
  std::thread starter([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(700));
    grpc::ServerBuilder b;
    b.AddListeningPort(c.address, grpc::InsecureServerCredentials());
    b.RegisterService(&service);
    server = b.BuildAndStart();
  });
  const auto t1 = Clock::now();
  riser::v1::GetRunRequest req;
  req.set_run_id("run-7");
  riser::v1::Run run;
  auto ctx = conn.Context(std::chrono::milliseconds(10000));
  const grpc::Status s = conn.stub().GetRun(ctx.get(), req, &run);
  const double waited = std::chrono::duration<double>(Clock::now() - t1).count();
  starter.join();
  ASSERT_NE(server, nullptr) << "could not listen on " << c.address;
  EXPECT_TRUE(s.ok()) << StatusCodeName(s.error_code()) << ": " << s.error_message();
  EXPECT_EQ(run.run_id(), "run-7");
  EXPECT_GE(waited, 0.6);  // it did wait for the server, which came up after 0.7 s
  server->Shutdown();
}

}  // namespace
}  // namespace riser::rpc
