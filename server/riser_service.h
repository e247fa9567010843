// The riser.v1.Riser gRPC service and the server that hosts it (with the standard health service
// and server reflection, so grpcurl and load balancers work without our proto files).
//
// The service is a translation layer: requests are checked (auth, ids, limits) and turned into
// calls of the durable queue (store/queue_db.h); files travel through the data directory:
//   DATA/riser.db                           the SQLite queue (WAL)
//   DATA/runs/run-N/result.h5               a succeeded run's result, as uploaded
//   DATA/runs/run-N/checkpoint.bin          the checkpoint of a released run
//   DATA/ensembles/ens-N/sweep-K.h5         mean profiles over the succeeded runs of sweep point K
// docs/service.md describes the schema, the state machine, leases, auth and crash safety.
#pragma once

#include <grpcpp/grpcpp.h>

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "riser/v1/service.grpc.pb.h"
#include "rpc/channel.h"
#include "server/auth.h"
#include "store/ensemble_h5.h"
#include "store/queue_db.h"

namespace riser::server {

struct ServerOptions {
  std::string listen = "127.0.0.1:50051";  // loopback unless told otherwise
  int max_message_bytes = 16 << 20;        // largest request or response message accepted
  std::string data_dir;                    // required: database and files
  std::vector<std::string> client_tokens;  // accepted for the client role
  std::vector<std::string> worker_tokens;  // accepted for the worker role
  // Without tokens the server refuses to start unless this is set and it listens on loopback.
  bool insecure_no_auth = false;
  // Without TLS the server refuses to listen off loopback unless this is set (then it warns).
  bool insecure_plaintext = false;
  int lease_seconds = 30;                       // lease time; workers heartbeat every third of it
  std::string tls_cert_file;                    // PEM certificate chain; with tls_key_file: TLS
  std::string tls_key_file;                     // PEM private key
  std::uint64_t max_result_bytes = 2ull << 30;  // largest result or checkpoint file accepted
  int reaper_interval_ms = 1000;                // how often expired leases are requeued
  store::QueueDb::Clock clock;                  // Unix ms; empty: the system clock (tests inject)
};

// A configuration the server refuses (riser-server exits 2 on it, as on any bad input).
class ServerConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// True for 127.0.0.0/8, ::1, localhost and unix sockets (literal addresses only; rpc/channel.h).
using rpc::IsLoopbackAddress;

// The warning riser-server logs at every start when it listens in plaintext off loopback (allowed
// by --insecure-plaintext); empty when it listens with TLS or on loopback.
std::string PlaintextWarning(const ServerOptions& options);

class RiserServiceImpl final : public riser::v1::Riser::Service {
 public:
  RiserServiceImpl(store::QueueDb& db, const ServerOptions& options);

  grpc::Status ValidateCase(grpc::ServerContext* context,
                            const riser::v1::ValidateCaseRequest* request,
                            riser::v1::ValidateCaseResponse* response) override;
  grpc::Status SubmitEnsemble(grpc::ServerContext* context,
                              const riser::v1::SubmitEnsembleRequest* request,
                              riser::v1::SubmitEnsembleResponse* response) override;
  grpc::Status GetRun(grpc::ServerContext* context, const riser::v1::GetRunRequest* request,
                      riser::v1::Run* response) override;
  grpc::Status GetEnsemble(grpc::ServerContext* context,
                           const riser::v1::GetEnsembleRequest* request,
                           riser::v1::Ensemble* response) override;
  grpc::Status ListRuns(grpc::ServerContext* context, const riser::v1::ListRunsRequest* request,
                        riser::v1::ListRunsResponse* response) override;
  grpc::Status WatchRun(grpc::ServerContext* context, const riser::v1::WatchRunRequest* request,
                        grpc::ServerWriter<riser::v1::Run>* writer) override;
  grpc::Status CancelRun(grpc::ServerContext* context, const riser::v1::CancelRunRequest* request,
                         riser::v1::Run* response) override;
  grpc::Status CancelEnsemble(grpc::ServerContext* context,
                              const riser::v1::CancelEnsembleRequest* request,
                              riser::v1::Ensemble* response) override;
  grpc::Status QueryMetrics(grpc::ServerContext* context,
                            const riser::v1::QueryMetricsRequest* request,
                            riser::v1::QueryMetricsResponse* response) override;
  grpc::Status GetEnsembleStats(grpc::ServerContext* context,
                                const riser::v1::GetEnsembleStatsRequest* request,
                                riser::v1::EnsembleStats* response) override;
  grpc::Status DownloadResult(grpc::ServerContext* context,
                              const riser::v1::DownloadResultRequest* request,
                              grpc::ServerWriter<riser::v1::FileChunk>* writer) override;
  grpc::Status LeaseRun(grpc::ServerContext* context, const riser::v1::LeaseRunRequest* request,
                        riser::v1::LeaseRunResponse* response) override;
  grpc::Status Heartbeat(grpc::ServerContext* context, const riser::v1::HeartbeatRequest* request,
                         riser::v1::HeartbeatResponse* response) override;
  grpc::Status UploadResult(grpc::ServerContext* context,
                            grpc::ServerReader<riser::v1::UploadResultRequest>* reader,
                            riser::v1::UploadResultResponse* response) override;
  grpc::Status FailRun(grpc::ServerContext* context, const riser::v1::FailRunRequest* request,
                       riser::v1::Run* response) override;
  grpc::Status ReleaseRun(grpc::ServerContext* context,
                          grpc::ServerReader<riser::v1::ReleaseRunRequest>* reader,
                          riser::v1::Run* response) override;
  grpc::Status DownloadCheckpoint(grpc::ServerContext* context,
                                  const riser::v1::DownloadCheckpointRequest* request,
                                  grpc::ServerWriter<riser::v1::FileChunk>* writer) override;

  // Ends long polls and watches promptly (server shutdown).
  void Stop();
  // Rewrites every ensemble average file that is missing or averages fewer runs than have
  // succeeded (after a crash between a run's commit and its average's write).
  void RegenerateAverages();
  // Updates the average file of one sweep point to the runs that have succeeded so far
  // (store::UpdateEnsembleAverage: streaming, one file open at a time).
  void UpdateAverage(std::int64_t ensemble_id, std::uint32_t sweep_point);

 private:
  riser::v1::Ensemble EnsembleMessage(const store::EnsembleRecord& e);
  // What the case of the sweep point allows the averaged datasets of a run file to declare.
  static store::AverageBounds AverageBoundsOf(const store::EnsembleRecord& e,
                                              std::uint32_t sweep_point);
  grpc::Status StreamFile(grpc::ServerContext* context, const std::string& path,
                          const std::string& sha256,
                          grpc::ServerWriter<riser::v1::FileChunk>* writer);
  std::string RunDir(std::int64_t run_id) const;

  store::QueueDb& db_;
  ServerOptions options_;
  Authenticator auth_;
  std::int64_t lease_ms_;
  std::size_t chunk_bytes_;
  std::atomic<bool> stopping_{false};
  std::mutex average_mu_;  // one average written at a time (HDF5 calls are serialised)
};

// A running server; port() is the one bound (useful with "127.0.0.1:0").
class RiserServer {
 public:
  // Opens (creating and migrating) DATA/riser.db, starts the lease reaper and listens. Throws
  // ServerConfigError naming the flag for a bad configuration (no tokens without
  // --insecure-no-auth, --insecure-no-auth off loopback, plaintext off loopback without
  // --insecure-plaintext, unreadable TLS files), and
  // std::runtime_error when it cannot listen or open the database.
  explicit RiserServer(const ServerOptions& options);
  ~RiserServer();
  int port() const { return port_; }
  void Wait() { server_->Wait(); }
  // Graceful: health NOT_SERVING, long polls end, in-flight calls get up to 2 s, reaper stops.
  void Shutdown();
  store::QueueDb& db() { return *db_; }
  RiserServiceImpl& service() { return *service_; }

 private:
  std::unique_ptr<store::QueueDb> db_;
  std::unique_ptr<RiserServiceImpl> service_;
  std::unique_ptr<grpc::Server> server_;
  int port_ = 0;
  std::mutex stop_mu_;
  std::condition_variable stop_cv_;
  bool stop_ = false;
  std::thread reaper_;
  std::thread regenerate_;
  std::once_flag shutdown_once_;
};

}  // namespace riser::server
