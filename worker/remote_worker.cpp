#include "worker/remote_worker.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <mutex>
#include <optional>
#include <sstream>
#include <thread>

#include "rpc/channel.h"
#include "rpc/file_transfer.h"
#include "rpc/token_file.h"
#include "store/h5_file.h"
#include "worker/lease_heartbeat.h"
#include "worker/local_run.h"
#include "worker/result_metrics.h"

namespace riser::worker {
namespace {

// Client stream of an upload (UploadResult, ReleaseRun): the header message, then the file at
// `path` (none when empty) in chunks of rpc::kChunkBytes, then the server's status. A file that
// cannot be read cancels the call and is INTERNAL.
template <class Request, class Writer>
grpc::Status SendHeaderAndFile(grpc::ClientContext& ctx, Writer& writer, const Request& header,
                               const std::string& path) {
  if (writer.Write(header) && !path.empty()) {
    try {
      rpc::ForEachChunk(path, [&](std::string_view bytes) {
        Request part;
        part.set_data(std::string(bytes));
        return writer.Write(part);
      });
    } catch (const std::exception& e) {
      ctx.TryCancel();
      writer.Finish();
      return grpc::Status(grpc::StatusCode::INTERNAL, e.what());
    }
  }
  writer.WritesDone();
  return writer.Finish();
}

namespace v1 = riser::v1;
using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

constexpr int kExitOk = 0;
constexpr int kExitBadInput = 2;
constexpr int kExitFailed = 3;

std::int64_t NowUnixMs() {
  return std::chrono::duration_cast<milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

std::string DefaultWorkerId() {
  char host[256] = {0};
  if (gethostname(host, sizeof host - 1) != 0) std::snprintf(host, sizeof host, "localhost");
  return std::string(host) + ":" + std::to_string(getpid());
}

// One log line on stderr: "riser-worker <id>: <text>" with the local time.
class Log {
 public:
  explicit Log(std::string id) : id_(std::move(id)) {}
  void operator()(const std::string& text) const {
    const std::time_t t = std::time(nullptr);
    std::tm tm{};
    localtime_r(&t, &tm);
    char stamp[32];
    std::strftime(stamp, sizeof stamp, "%H:%M:%S", &tm);
    std::lock_guard<std::mutex> lock(mu_);
    std::cerr << stamp << " riser-worker " << id_ << ": " << text << std::endl;
  }

 private:
  std::string id_;
  mutable std::mutex mu_;
};

// Sleeps up to `d`, waking early when `stop` is set. Returns false when stopped.
bool SleepUnlessStopped(milliseconds d, const std::atomic<bool>& stop) {
  const auto until = Clock::now() + d;
  while (Clock::now() < until) {
    if (stop.load()) return false;
    std::this_thread::sleep_for(std::min<Clock::duration>(milliseconds(50), until - Clock::now()));
  }
  return !stop.load();
}

// Pauses between retries: 0.2 s doubling to 5 s.
class Backoff {
 public:
  milliseconds Next() {
    const milliseconds d = delay_;
    delay_ = std::min(milliseconds(5000), delay_ * 2);
    return d;
  }
  void Reset() { delay_ = milliseconds(200); }

 private:
  milliseconds delay_{200};
};

// The progress of the current run, written by the solver thread and read by the heartbeat thread.
class ProgressState {
 public:
  void Update(std::uint64_t step, double t, double end) {
    std::lock_guard<std::mutex> lock(mu_);
    const auto now = Clock::now();
    if (!started_) {
      started_ = true;
      window_start_ = now;
      window_step_ = step;
      window_t_ = t;  // a restarted run starts late in simulated time
    }
    step_ = step;
    t_ = t;
    end_ = end;
    const double span = std::chrono::duration<double>(now - window_start_).count();
    if (span >= 2.0) {  // steps per second over the last few seconds
      rate_ = static_cast<double>(step - window_step_) / span;
      rate_t_ = (t - window_t_) / span;
      window_start_ = now;
      window_step_ = step;
      window_t_ = t;
    } else if (rate_ == 0 && span > 0.2) {
      rate_ = static_cast<double>(step - window_step_) / span;
      rate_t_ = (t - window_t_) / span;
    }
  }
  v1::Progress Snapshot() const {
    std::lock_guard<std::mutex> lock(mu_);
    v1::Progress p;
    p.set_sim_time_s(t_);
    p.set_end_time_s(end_);
    p.set_step(step_);
    p.set_steps_per_s(rate_);
    p.set_eta_s(rate_t_ > 0 ? std::max(0.0, (end_ - t_) / rate_t_) : 0.0);
    p.set_updated_unix_ms(NowUnixMs());
    return p;
  }

 private:
  mutable std::mutex mu_;
  bool started_ = false;
  std::uint64_t step_ = 0;
  double t_ = 0, end_ = 0;
  double rate_ = 0, rate_t_ = 0;
  Clock::time_point window_start_;
  std::uint64_t window_step_ = 0;
  double window_t_ = 0;
};

class LeaseDir;

class Worker {
 public:
  Worker(const RemoteWorkerOptions& o, const std::atomic<bool>& stop, rpc::Connection& conn)
      : o_(o), stop_(stop), conn_(conn), log_(o.worker_id) {}

  int Loop();

 private:
  enum class Handled { kStored, kReleased, kDropped, kFailed };

  // Stages the lease, runs its case with the heartbeat on, then reports how it ended.
  Handled HandleLease(const v1::Lease& lease);
  // The case file, or the checkpoint to restart from, into `lo`. A handled lease when they
  // cannot be had (the lease was failed or dropped), nothing otherwise.
  std::optional<Handled> PrepareInputs(const v1::Lease& lease, const LeaseDir& dir,
                                       LocalRunOptions* lo);
  // After the run: upload the result, release with the checkpoint, fail or drop the lease.
  Handled Finish(const v1::Lease& lease, const LocalRunOptions& lo, const LocalRunOutcome& outcome,
                 const ProgressState& progress, LeaseHeartbeat& heartbeat);
  Handled FinishDone(const v1::Lease& lease, const LocalRunOptions& lo, LeaseHeartbeat& heartbeat);
  Handled FinishCheckpointed(const v1::Lease& lease, const LocalRunOptions& lo,
                             const LocalRunOutcome& outcome, const v1::Progress& progress);
  // Retries `call` while its status is transient, until it succeeds, fails for good, `budget`
  // passes, or `give_up()` says so. Logs each failed attempt.
  grpc::Status Retry(
      const std::string& rpc, milliseconds budget, const std::function<grpc::Status()>& call,
      const std::function<bool()>& give_up = [] { return false; });
  grpc::Status Upload(const v1::Lease& lease, const std::string& result_path,
                      const std::vector<v1::MetricRow>& metrics, double wall_time_s,
                      v1::UploadResultResponse* response);
  grpc::Status Release(const v1::Lease& lease, const std::string& checkpoint_path,
                       const v1::Progress& progress);
  grpc::Status Fail(const v1::Lease& lease, const std::string& reason, bool retryable);

  // LeaseRun, cancellable from another thread (TryCancel on stop).
  grpc::Status LeaseOnce(v1::LeaseRunResponse* response);

  const RemoteWorkerOptions& o_;
  const std::atomic<bool>& stop_;
  rpc::Connection& conn_;
  Log log_;
  std::mutex lease_ctx_mu_;
  grpc::ClientContext* lease_ctx_ = nullptr;
};

grpc::Status Worker::Retry(const std::string& rpc, milliseconds budget,
                           const std::function<grpc::Status()>& call,
                           const std::function<bool()>& give_up) {
  const auto deadline = Clock::now() + budget;
  Backoff backoff;
  while (true) {
    grpc::Status s = call();
    if (s.ok() || !rpc::IsTransient(s)) return s;
    if (Clock::now() >= deadline || give_up()) return s;
    const milliseconds pause = backoff.Next();
    log_(rpc::FormatRpcError(rpc, s, o_.server, "") + "; retrying in " +
         std::to_string(pause.count()) + " ms");
    std::this_thread::sleep_for(pause);
  }
}

grpc::Status Worker::LeaseOnce(v1::LeaseRunResponse* response) {
  v1::LeaseRunRequest req;
  req.set_worker_id(o_.worker_id);
  req.set_threads(static_cast<std::uint32_t>(o_.threads));
  req.set_wait_ms(o_.poll_ms);
  auto ctx = conn_.Context(milliseconds(o_.poll_ms + 15000));
  {
    std::lock_guard<std::mutex> lock(lease_ctx_mu_);
    lease_ctx_ = ctx.get();
  }
  grpc::Status s = conn_.stub().LeaseRun(ctx.get(), req, response);
  {
    std::lock_guard<std::mutex> lock(lease_ctx_mu_);
    lease_ctx_ = nullptr;
  }
  return s;
}

int Worker::Loop() {
  // Cancels a pending long poll as soon as a stop is asked for.
  std::atomic<bool> loop_done{false};
  std::thread watcher([&] {
    while (!loop_done.load()) {
      if (stop_.load()) {
        std::lock_guard<std::mutex> lock(lease_ctx_mu_);
        if (lease_ctx_ != nullptr) lease_ctx_->TryCancel();
      }
      std::this_thread::sleep_for(milliseconds(50));
    }
  });
  struct Join {
    std::atomic<bool>& done;
    std::thread& t;
    ~Join() {
      done = true;
      t.join();
    }
  } join{loop_done, watcher};

  log_("serving " + o_.server + " with " + std::to_string(o_.threads) + " thread(s), work dir " +
       o_.work_dir);
  Backoff backoff;
  bool unavailable = false;
  while (!stop_.load()) {
    v1::LeaseRunResponse resp;
    const grpc::Status s = LeaseOnce(&resp);
    if (!s.ok()) {
      if (stop_.load()) break;
      if (!rpc::IsTransient(s)) {
        log_(rpc::FormatRpcError("LeaseRun", s, o_.server, "") + "; giving up");
        return kExitBadInput;
      }
      const milliseconds pause = backoff.Next();
      log_(rpc::FormatRpcError("LeaseRun", s, o_.server, "") + "; retrying in " +
           std::to_string(pause.count()) + " ms");
      unavailable = true;
      SleepUnlessStopped(pause, stop_);
      continue;
    }
    if (unavailable) log_("server " + o_.server + " reachable again");
    unavailable = false;
    backoff.Reset();
    if (!resp.has_run()) continue;
    const Handled h = HandleLease(resp.lease());
    if (o_.once) return h == Handled::kStored || h == Handled::kReleased ? kExitOk : kExitFailed;
  }
  log_("stopped");
  return kExitOk;
}

// The staging folder of one lease attempt: emptied when made, removed when the lease is handled.
class LeaseDir {
 public:
  LeaseDir(const std::string& work_dir, const v1::Lease& lease)
      : path_(std::filesystem::path(work_dir) /
              (lease.run_id() + "-attempt" + std::to_string(lease.attempt()))) {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
    std::filesystem::create_directories(path_, ec);
  }
  ~LeaseDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  LeaseDir(const LeaseDir&) = delete;
  LeaseDir& operator=(const LeaseDir&) = delete;

  std::string File(const char* name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

Worker::Handled Worker::HandleLease(const v1::Lease& lease) {
  log_("leased " + lease.run_id() + " (attempt " + std::to_string(lease.attempt()) + ", seed " +
       std::to_string(lease.seed()) + (lease.has_checkpoint() ? ", from its checkpoint" : "") +
       ")");
  const LeaseDir dir(o_.work_dir, lease);
  if (stop_.load()) {  // the stop came while the lease was on its way: give it straight back
    Release(lease, "", v1::Progress());
    return Handled::kReleased;
  }
  LocalRunOptions lo;
  lo.threads = o_.threads;
  lo.out_path = dir.File("result.h5");
  lo.checkpoint_path = dir.File("checkpoint.h5");
  lo.progress = o_.progress;
  if (const std::optional<Handled> refused = PrepareInputs(lease, dir, &lo)) return *refused;

  ProgressState progress;
  lo.on_step = [&](std::uint64_t step, double t, double end) { progress.Update(step, t, end); };
  lo.stop_requested = &stop_;
  LeaseHeartbeat heartbeat(
      conn_, lease, [&] { return progress.Snapshot(); },
      [this](const std::string& text) { log_(text); });
  lo.abort_requested = &heartbeat.gone_flag();
  const LocalRunOutcome outcome = RunLocalCase(lo);
  return Finish(lease, lo, outcome, progress, heartbeat);
}

std::optional<Worker::Handled> Worker::PrepareInputs(const v1::Lease& lease, const LeaseDir& dir,
                                                     LocalRunOptions* lo) {
  const std::string& run = lease.run_id();
  if (!lease.has_checkpoint()) {
    lo->case_path = dir.File("case.textproto");
    std::ofstream out(lo->case_path);
    out << lease.case_textproto();
    if (out) return std::nullopt;
    const std::string why = lo->case_path + ": cannot write the case";
    log_(run + ": " + why);
    Fail(lease, why, true);
    return Handled::kFailed;
  }
  const std::string restart = dir.File("restart.h5");
  rpc::ReceiveResult got;
  const grpc::Status s = Retry("DownloadCheckpoint", milliseconds(30000), [&] {
    v1::DownloadCheckpointRequest req;
    req.set_run_id(run);
    req.set_lease_token(lease.lease_token());
    auto ctx = conn_.Context(milliseconds(120000));
    auto reader = conn_.stub().DownloadCheckpoint(ctx.get(), req);
    got = rpc::ReceiveFile(*reader, restart);
    return got.status;
  });
  if (s.ok() && got.ok()) {
    lo->restart_path = restart;
    return std::nullopt;
  }
  const std::string why = !s.ok() ? rpc::FormatRpcError("DownloadCheckpoint", s, o_.server, "")
                                  : "checkpoint download: " + got.error;
  log_(run + ": " + why);
  if (s.error_code() == grpc::StatusCode::FAILED_PRECONDITION) return Handled::kDropped;
  Fail(lease, why, true);
  return Handled::kFailed;
}

Worker::Handled Worker::Finish(const v1::Lease& lease, const LocalRunOptions& lo,
                               const LocalRunOutcome& outcome, const ProgressState& progress,
                               LeaseHeartbeat& heartbeat) {
  const std::string& run = lease.run_id();
  switch (outcome.end) {
    case RunEnd::kDone:
      return FinishDone(lease, lo, heartbeat);
    case RunEnd::kCheckpointed:
      heartbeat.Stop();
      return FinishCheckpointed(lease, lo, outcome, progress.Snapshot());
    case RunEnd::kAborted:
      log_(run + ": stopped at step " + std::to_string(outcome.step) + " because " +
           heartbeat.WhyGone() + "; nothing uploaded");
      return Handled::kDropped;
    case RunEnd::kBadInput:
      heartbeat.Stop();
      Fail(lease, "invalid case: " + outcome.message, false);
      return Handled::kFailed;
    case RunEnd::kDiverged:
      heartbeat.Stop();
      Fail(lease, outcome.message, false);
      return Handled::kFailed;
    case RunEnd::kFailed:
      heartbeat.Stop();
      Fail(lease, outcome.message, true);
      return Handled::kFailed;
  }
  return Handled::kFailed;
}

Worker::Handled Worker::FinishDone(const v1::Lease& lease, const LocalRunOptions& lo,
                                   LeaseHeartbeat& heartbeat) {
  const std::string& run = lease.run_id();
  if (heartbeat.gone()) {
    log_(run + ": finished, but " + heartbeat.WhyGone() + "; not uploading");
    return Handled::kDropped;
  }
  std::vector<v1::MetricRow> metrics;
  double wall = 0;
  try {
    metrics = MetricsFromResult(lo.out_path);
    wall = store::H5Reader(lo.out_path).ReadDoubleAttribute("/", "wall_time_s");
  } catch (const std::exception& e) {
    const std::string why = std::string("reading the metrics of the result: ") + e.what();
    log_(run + ": " + why);
    heartbeat.Stop();
    Fail(lease, why, true);
    return Handled::kFailed;
  }
  v1::UploadResultResponse resp;
  // The heartbeat keeps the lease while the upload is retried (e.g. the server restarting).
  const grpc::Status s = Retry(
      "UploadResult", milliseconds(120000),
      [&] { return Upload(lease, lo.out_path, metrics, wall, &resp); },
      [&] { return heartbeat.gone(); });
  heartbeat.Stop();
  if (!s.ok()) {
    log_(run + ": " + rpc::FormatRpcError("UploadResult", s, o_.server, "") +
         "; the result is not stored" + (heartbeat.gone() ? " (" + heartbeat.WhyGone() + ")" : ""));
    return Handled::kFailed;
  }
  log_(run + ": result uploaded (" + std::to_string(metrics.size()) + " metrics" +
       (resp.duplicate() ? ", duplicate" : "") + "), run " + v1::RunState_Name(resp.run().state()));
  return Handled::kStored;
}

Worker::Handled Worker::FinishCheckpointed(const v1::Lease& lease, const LocalRunOptions& lo,
                                           const LocalRunOutcome& outcome,
                                           const v1::Progress& progress) {
  const std::string& run = lease.run_id();
  const grpc::Status s = Release(lease, lo.checkpoint_path, progress);
  if (!s.ok()) {
    log_(run + ": " + rpc::FormatRpcError("ReleaseRun", s, o_.server, "") +
         "; the lease will expire instead");
    return Handled::kFailed;
  }
  log_(run + ": released with its checkpoint at step " + std::to_string(outcome.step));
  return Handled::kReleased;
}

grpc::Status Worker::Upload(const v1::Lease& lease, const std::string& result_path,
                            const std::vector<v1::MetricRow>& metrics, double wall_time_s,
                            v1::UploadResultResponse* response) {
  rpc::FileDigest digest;
  try {
    digest = rpc::DigestFile(result_path);
  } catch (const std::exception& e) {
    return grpc::Status(grpc::StatusCode::INTERNAL, e.what());
  }
  auto ctx = conn_.Context(milliseconds(300000));
  auto writer = conn_.stub().UploadResult(ctx.get(), response);
  v1::UploadResultRequest header;
  auto* h = header.mutable_header();
  h->set_run_id(lease.run_id());
  h->set_lease_token(lease.lease_token());
  for (const auto& m : metrics) *h->add_metrics() = m;
  h->set_total_bytes(digest.bytes);
  h->set_sha256(digest.sha256);
  h->set_wall_time_s(wall_time_s);
  return SendHeaderAndFile(*ctx, *writer, header, result_path);
}

grpc::Status Worker::Release(const v1::Lease& lease, const std::string& checkpoint_path,
                             const v1::Progress& progress) {
  rpc::FileDigest digest;
  if (!checkpoint_path.empty()) {
    try {
      digest = rpc::DigestFile(checkpoint_path);
    } catch (const std::exception& e) {
      log_(lease.run_id() + ": " + e.what() + "; releasing without a checkpoint");
    }
  }
  return Retry("ReleaseRun", milliseconds(15000), [&] {
    v1::Run run;
    auto ctx = conn_.Context(milliseconds(120000));
    auto writer = conn_.stub().ReleaseRun(ctx.get(), &run);
    v1::ReleaseRunRequest header;
    auto* h = header.mutable_header();
    h->set_run_id(lease.run_id());
    h->set_lease_token(lease.lease_token());
    h->set_checkpoint_bytes(digest.bytes);
    h->set_checkpoint_sha256(digest.sha256);
    *h->mutable_progress() = progress;
    return SendHeaderAndFile(*ctx, *writer, header, digest.bytes > 0 ? checkpoint_path : "");
  });
}

grpc::Status Worker::Fail(const v1::Lease& lease, const std::string& reason, bool retryable) {
  std::string text = reason;
  while (!text.empty() && text.back() == '\n') text.pop_back();
  log_(lease.run_id() + ": failed (" + (retryable ? "retryable" : "not retryable") + "): " + text);
  const grpc::Status s = Retry("FailRun", milliseconds(30000), [&] {
    v1::FailRunRequest req;
    req.set_run_id(lease.run_id());
    req.set_lease_token(lease.lease_token());
    req.set_reason(text);
    req.set_retryable(retryable);
    v1::Run run;
    auto ctx = conn_.Context(milliseconds(10000));
    return conn_.stub().FailRun(ctx.get(), req, &run);
  });
  if (!s.ok()) log_(rpc::FormatRpcError("FailRun", s, o_.server, ""));
  return s;
}

}  // namespace

int RunRemoteWorker(const RemoteWorkerOptions& options, const std::atomic<bool>& stop) {
  RemoteWorkerOptions o = options;
  if (o.worker_id.empty()) o.worker_id = DefaultWorkerId();
  if (o.threads < 1) {
    std::cerr << "riser-worker: --threads = " << o.threads << ": must be >= 1\n";
    return kExitBadInput;
  }
  if (o.poll_ms > 30000) o.poll_ms = 30000;  // the server's limit
  std::string token;
  try {
    token = rpc::ReadFirstToken(o.token_file, "--token-file");
  } catch (const std::exception& e) {
    std::cerr << "riser-worker: " << e.what() << "\n";
    return kExitBadInput;
  }
  bool own_dir = false;
  if (o.work_dir.empty()) {
    o.work_dir =
        (std::filesystem::temp_directory_path() / ("riser-worker-" + std::to_string(getpid())))
            .string();
    own_dir = true;
  }
  std::error_code ec;
  std::filesystem::create_directories(o.work_dir, ec);
  if (ec || !std::filesystem::is_directory(o.work_dir)) {
    std::cerr << "riser-worker: --work-dir " << o.work_dir << ": cannot create the folder"
              << (ec ? ": " + ec.message() : "") << "\n";
    return kExitBadInput;
  }
  int rc = kExitOk;
  try {
    rpc::ChannelConfig config;
    config.address = o.server;
    config.token = token;
    config.tls_ca_path = o.tls_ca;
    config.max_message_bytes = o.max_message_bytes;
    config.insecure_plaintext = o.insecure_plaintext;
    rpc::Connection conn(config);
    if (rpc::SendsTokenInPlaintextOffLoopback(config)) {
      std::cerr << "riser-worker: warning: sending the token in plaintext to " << o.server
                << " (--insecure-plaintext)\n";
    }
    Worker w(o, stop, conn);
    rc = w.Loop();
  } catch (const rpc::ChannelError& e) {
    std::cerr << "riser-worker: " << e.what() << "\n";
    rc = kExitBadInput;
  } catch (const std::exception& e) {
    std::cerr << "riser-worker: unexpected error: " << e.what() << "\n";
    rc = kExitFailed;
  }
  if (own_dir) std::filesystem::remove_all(o.work_dir, ec);
  return rc;
}

}  // namespace riser::worker
