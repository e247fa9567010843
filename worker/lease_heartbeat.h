// The heartbeat of one lease: a thread that sends Heartbeat at once, then every
// heartbeat_interval_ms of the lease (at least 100 ms), with the run's progress, until it is
// stopped. It never acts on the run itself: it records what the server said, and the run loop
// polls it (gone_flag() is the run's abort flag).
//
// - Cancelled: the server answered cancel (the run was cancelled).
// - Lost: the server answered FAILED_PRECONDITION or NOT_FOUND (the lease was lost or expired);
//   the first such message is kept.
// - Any other failed call is logged and the heartbeat goes on.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <string>
#include <thread>

#include "rpc/channel.h"

namespace riser::worker {

class LeaseHeartbeat {
 public:
  using ProgressFn = std::function<riser::v1::Progress()>;
  using LogFn = std::function<void(const std::string&)>;

  // Starts the thread; `lease`, `conn`, `progress` and `log` must outlive this object.
  LeaseHeartbeat(rpc::Connection& conn, const riser::v1::Lease& lease, ProgressFn progress,
                 LogFn log);
  // Stops and joins the thread.
  ~LeaseHeartbeat();
  LeaseHeartbeat(const LeaseHeartbeat&) = delete;
  LeaseHeartbeat& operator=(const LeaseHeartbeat&) = delete;

  // Stops and joins the thread; no heartbeat is sent after it returns. Idempotent.
  void Stop();

  bool cancelled() const { return cancelled_.load(); }
  bool lost() const { return lost_.load(); }
  // Cancelled or lost: the run must stop and nothing be uploaded.
  bool gone() const { return gone_.load(); }
  const std::atomic<bool>& gone_flag() const { return gone_; }
  // "it was cancelled" or "the lease was lost: <server message>".
  std::string WhyGone() const;

 private:
  void Beat();
  void Loop();

  rpc::Connection& conn_;
  const riser::v1::Lease& lease_;
  ProgressFn progress_;
  LogFn log_;
  std::chrono::milliseconds interval_;
  std::atomic<bool> gone_{false}, cancelled_{false}, lost_{false};
  mutable std::mutex why_mu_;
  std::string lost_why_;
  std::mutex mu_;
  std::condition_variable cv_;
  bool done_ = false;
  std::thread thread_;  // last: started once every other member is ready
};

}  // namespace riser::worker
