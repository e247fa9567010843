// The riser.v1.Riser gRPC service and the server that hosts it (with the standard health service
// and server reflection, so grpcurl and load balancers work without our proto files).
#pragma once

#include <grpcpp/grpcpp.h>

#include <memory>
#include <string>

#include "riser/v1/service.grpc.pb.h"

namespace riser::server {

class RiserServiceImpl final : public riser::v1::Riser::Service {
 public:
  grpc::Status ValidateCase(grpc::ServerContext* context,
                            const riser::v1::ValidateCaseRequest* request,
                            riser::v1::ValidateCaseResponse* response) override;
};

struct ServerOptions {
  std::string listen = "127.0.0.1:50051";  // loopback unless told otherwise
  int max_message_bytes = 16 << 20;        // largest request or response accepted
};

// A running server; port() is the one bound (useful with "127.0.0.1:0").
class RiserServer {
 public:
  explicit RiserServer(const ServerOptions& options);
  ~RiserServer();
  int port() const { return port_; }
  void Wait() { server_->Wait(); }
  void Shutdown() { server_->Shutdown(); }

 private:
  RiserServiceImpl service_;
  std::unique_ptr<grpc::Server> server_;
  int port_ = 0;
};

}  // namespace riser::server
