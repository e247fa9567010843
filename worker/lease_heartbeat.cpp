#include "worker/lease_heartbeat.h"

#include <algorithm>
#include <utility>

namespace riser::worker {

namespace v1 = riser::v1;
using std::chrono::milliseconds;

LeaseHeartbeat::LeaseHeartbeat(rpc::Connection& conn, const v1::Lease& lease, ProgressFn progress,
                               LogFn log)
    : conn_(conn),
      lease_(lease),
      progress_(std::move(progress)),
      log_(std::move(log)),
      interval_(std::max<std::uint32_t>(100, lease.heartbeat_interval_ms())),
      thread_([this] { Loop(); }) {}

LeaseHeartbeat::~LeaseHeartbeat() { Stop(); }

void LeaseHeartbeat::Stop() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (done_) return;
    done_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

std::string LeaseHeartbeat::WhyGone() const {
  if (cancelled_) return "it was cancelled";
  std::lock_guard<std::mutex> lock(why_mu_);
  return "the lease was lost: " + lost_why_;
}

void LeaseHeartbeat::Loop() {
  std::unique_lock<std::mutex> lock(mu_);
  while (!done_) {
    lock.unlock();
    Beat();
    lock.lock();
    cv_.wait_for(lock, interval_, [&] { return done_; });
  }
}

void LeaseHeartbeat::Beat() {
  v1::HeartbeatRequest req;
  req.set_run_id(lease_.run_id());
  req.set_lease_token(lease_.lease_token());
  *req.mutable_progress() = progress_();
  v1::HeartbeatResponse resp;
  auto ctx = conn_.Context(std::max(interval_, milliseconds(5000)));
  const grpc::Status s = conn_.stub().Heartbeat(ctx.get(), req, &resp);
  if (s.ok() && resp.cancel()) {
    cancelled_ = true;
    gone_ = true;
  } else if (s.error_code() == grpc::StatusCode::FAILED_PRECONDITION ||
             s.error_code() == grpc::StatusCode::NOT_FOUND) {
    {
      std::lock_guard<std::mutex> why_lock(why_mu_);
      if (lost_why_.empty()) lost_why_ = s.error_message();
    }
    lost_ = true;
    gone_ = true;
  } else if (!s.ok()) {
    log_(rpc::FormatRpcError("Heartbeat", s, conn_.config().address, ""));
  }
}

}  // namespace riser::worker
