// Shared by the service tests: a temporary directory, tokens, an in-process server on a loopback
// port picked by the OS, and a small result HDF5 file.
#pragma once

#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>
#include <stdlib.h>

#include <condition_variable>
#include <filesystem>
#include <fstream>
#include <memory>
#include <mutex>
#include <sstream>
#include <string>
#include <vector>

#include "riser/v1/service.grpc.pb.h"
#include "rpc/token_file.h"
#include "server/riser_service.h"
#include "store/h5_file.h"

namespace riser::test_util {

// A fresh directory under TMPDIR, removed with everything in it.
class TempDir {
 public:
  TempDir() {
    std::string tmpl = (std::filesystem::temp_directory_path() / "riser-test-XXXXXX").string();
    if (!mkdtemp(tmpl.data())) throw std::runtime_error("mkdtemp failed");
    path_ = tmpl;
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

inline const std::string kClientToken = "client-token-0123456789abcdef";
inline const std::string kWorkerToken = "worker-token-0123456789abcdef";

inline std::string ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

inline std::string CaseText(const std::string& name) {
  return ReadText(std::string(RISER_SOURCE_DIR) + "/cases/" + name + ".textproto");
}

// The root attributes every result carries (worker/result_writer.h): what the average's /members
// records of each run.
inline void WriteResultIdentity(store::H5Writer& w) {
  w.SetAttribute("/", "case_textproto", std::string("name: \"small\"\nseed: 1\n"));
  w.SetAttribute("/", "case_sha256", std::string(64, '0'));
  w.SetAttributeUint64("/", "seed", 1);
  w.SetAttribute("/", "solver_version", std::string("riser test"));
  w.SetAttribute("/", "build_isa", std::string("x86-64-v3"));
}

// A result file like the worker's, reduced to its identity attributes, /grid and /mean on a 3 x 4
// grid; every value is `level` + its cell index, so averages are easy to check by hand.
inline std::string WriteSmallResult(const std::string& path, double level) {
  {
    store::H5Writer w(path);
    const std::vector<double> x = {0.25, 0.75, 1.25, 1.75}, y = {0.5, 1.5, 2.5};
    w.WriteVector("/grid/x", x);
    w.WriteVector("/grid/y", y);
    for (const char* f : {"eps_s", "vp_x", "vp_y", "ug_x", "ug_y"}) {
      std::vector<double> v(12);
      for (int i = 0; i < 12; ++i) v[i] = level + i;
      w.WriteMatrix(std::string("/mean/") + f, 3, 4, v);
    }
    WriteResultIdentity(w);
    w.Commit();
  }
  return ReadText(path);
}

// A server in process, with its data in a temporary directory and both roles' tokens.
class ServerFixture {
 public:
  explicit ServerFixture(server::ServerOptions o = {}) {
    o.listen = "127.0.0.1:0";
    o.data_dir = dir_.path() + "/data";
    if (o.client_tokens.empty()) o.client_tokens = {kClientToken};
    if (o.worker_tokens.empty()) o.worker_tokens = {kWorkerToken};
    server_ = std::make_unique<server::RiserServer>(o);
    grpc::ChannelArguments args;
    args.SetMaxReceiveMessageSize(64 << 20);
    args.SetMaxSendMessageSize(64 << 20);
    channel_ = grpc::CreateCustomChannel(address(), grpc::InsecureChannelCredentials(), args);
    stub_ = riser::v1::Riser::NewStub(channel_);
  }
  std::string address() const { return "127.0.0.1:" + std::to_string(server_->port()); }
  riser::v1::Riser::Stub& stub() { return *stub_; }
  std::shared_ptr<grpc::Channel> channel() { return channel_; }
  server::RiserServer& server() { return *server_; }
  const std::string& tmp() const { return dir_.path(); }

 private:
  TempDir dir_;
  std::unique_ptr<server::RiserServer> server_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<riser::v1::Riser::Stub> stub_;
};

// A client context carrying `token` (none when empty).
inline std::unique_ptr<grpc::ClientContext> Ctx(const std::string& token, int deadline_s = 30) {
  auto c = std::make_unique<grpc::ClientContext>();
  if (!token.empty()) c->AddMetadata("authorization", rpc::BearerValue(token));
  c->set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(deadline_s));
  return c;
}

// A unary call through the generic stub (raw bytes in and out), waited for: the synchronous form
// of GenericStub::UnaryCall, for calls made without our generated stubs.
inline grpc::Status GenericUnaryCall(grpc::GenericStub& generic, grpc::ClientContext* ctx,
                                     const std::string& method, const grpc::ByteBuffer* request,
                                     grpc::ByteBuffer* reply) {
  std::mutex mu;
  std::condition_variable cv;
  bool done = false;
  grpc::Status status;
  generic.UnaryCall(ctx, method, grpc::StubOptions(), request, reply, [&](grpc::Status s) {
    std::lock_guard<std::mutex> lock(mu);
    status = s;
    done = true;
    cv.notify_one();
  });
  std::unique_lock<std::mutex> lock(mu);
  cv.wait(lock, [&] { return done; });
  return status;
}

}  // namespace riser::test_util
