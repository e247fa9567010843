// `riser watch ID`: follows a run (a progress bar, from the WatchRun stream) or an ensemble
// (polled with GetEnsemble) until it ends; exit 0 when everything succeeded, 3 when not.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <thread>

#include "client/command.h"
#include "client/command_list.h"
#include "client/connection.h"
#include "client/format.h"
#include "client/run_id_arg.h"

namespace riser::client {
namespace {

namespace v1 = riser::v1;
using std::chrono::milliseconds;
using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

// Progress display: a redrawn line on a terminal, a line per change otherwise; nothing for --json.
class Display {
 public:
  Display(std::ostream& out, bool json) : out_(out), json_(json), tty_(isatty(STDOUT_FILENO)) {}
  void Show(const std::string& line) {
    if (json_) return;
    if (tty_ && &out_ == &std::cout) {
      out_ << "\r" << line << "\033[K" << std::flush;
      pending_ = true;
    } else if (line != last_) {
      out_ << line << "\n" << std::flush;
    }
    last_ = line;
  }
  // Ends a redrawn line, so that what follows starts on a line of its own.
  void End() {
    if (pending_) out_ << "\n" << std::flush;
    pending_ = false;
  }

 private:
  std::ostream& out_;
  bool json_;
  bool tty_;
  bool pending_ = false;
  std::string last_;
};

std::string Bar(double frac, int width) {
  const int filled = static_cast<int>(std::lround(std::clamp(frac, 0.0, 1.0) * width));
  return "[" + std::string(filled, '#') + std::string(width - filled, '.') + "]";
}

std::string RunLine(const v1::Run& r) {
  const auto& p = r.progress();
  std::string line = r.run_id() + " " + StateName(r.state());
  if (r.state() == v1::RUNNING || r.state() == v1::LEASED || r.state() == v1::SUCCEEDED) {
    const double frac = r.state() == v1::SUCCEEDED ? 1.0 : Fraction(p);
    line += " " + Bar(frac, 30) + " " + Num(100 * frac, false) + "%";
    if (p.end_time_s() > 0) {
      line += "  t = " + Num(p.sim_time_s(), false) + " / " + Num(p.end_time_s(), false) + " s";
    }
    if (r.state() != v1::SUCCEEDED && p.steps_per_s() > 0) {
      line += "  " + Num(p.steps_per_s(), false) + " steps/s  eta " + FormatDuration(p.eta_s());
    }
  }
  if (r.attempts_used() > 1) line += "  (attempt " + std::to_string(r.attempts_used()) + ")";
  return line;
}

std::string EnsembleLine(const v1::Ensemble& e) {
  const double frac =
      e.total() > 0 ? double(e.succeeded() + e.failed() + e.cancelled()) / e.total() : 0.0;
  return e.ensemble_id() + " " + Bar(frac, 30) + " " + Counts(e);
}

class WatchCommand : public Command {
 public:
  void Register(CLI::App& app) override;
  int Run(std::ostream& out, std::ostream& err) override;

 private:
  int WatchRun(std::ostream& out, std::ostream& err);
  int WatchEnsemble(std::ostream& out, std::ostream& err);
  // Reads one WatchRun stream to its end into `run`; true if it showed a terminal state.
  bool ReadRunStream(v1::Run& run, grpc::Status& status, std::ostream& out);
  int RunEnded(const v1::Run& run, std::ostream& out, std::ostream& err);
  int EnsembleEnded(const v1::Ensemble& e, std::ostream& out, std::ostream& err);
  // The server answered: a later failure starts a new reconnect period.
  void Reached();
  // After a failed call: nullopt to wait 500 ms and call again, else the exit code. A failure
  // is retried only when it is transient, the server has answered once, and it has been out of
  // reach for at most --reconnect seconds.
  std::optional<int> AfterFailure(const std::string& rpc, const grpc::Status& s, std::ostream& err);
  // True (with the message written) once --max-wait has passed.
  bool TimedOut(std::ostream& err);

  ConnectionFlags c_;
  std::string id_;
  std::uint32_t interval_ms_ = 500;
  double max_wait_s_ = 0;    // 0: no limit
  double reconnect_s_ = 60;  // how long to keep retrying a lost server

  std::unique_ptr<rpc::Connection> conn_;
  std::optional<Display> display_;
  Clock::time_point start_;
  bool connected_ = false;  // reached the server at least once
  bool lost_ = false;       // the server is out of reach since lost_since_
  Clock::time_point lost_since_;
};

void WatchCommand::Register(CLI::App& app) {
  sub_ = app.add_subcommand(
      "watch", "Follow a run (progress bar) or an ensemble until it ends: exit 0 succeeded, 3 not");
  sub_->add_option("ID", id_, "ens-<n> or run-<n>")->required();
  sub_->add_option("--interval-ms", interval_ms_, "update interval (default 500)")
      ->check(CLI::Range(50u, 60000u));
  sub_->add_option("--max-wait", max_wait_s_,
                   "give up (exit 3) after this many seconds (default: no limit)");
  sub_->add_option("--reconnect", reconnect_s_,
                   "keep retrying a lost server this many seconds (default 60)");
  AddConnectionFlags(sub_, c_, false);
}

int WatchCommand::Run(std::ostream& out, std::ostream& err) {
  const IdKind kind = IdKindOf(id_);
  if (kind == IdKind::kBad) return BadId(id_, err);
  auto r = Connect(c_, err);
  if (!r.conn) return r.exit_code;
  conn_ = std::move(r.conn);
  start_ = Clock::now();
  display_.emplace(out, c_.json);
  return kind == IdKind::kRun ? WatchRun(out, err) : WatchEnsemble(out, err);
}

int WatchCommand::WatchRun(std::ostream& out, std::ostream& err) {
  while (true) {
    v1::Run run;
    grpc::Status status;
    if (ReadRunStream(run, status, out)) return RunEnded(run, out, err);
    if (TimedOut(err)) return kExitFailed;
    if (status.ok()) continue;  // the stream ended without a terminal state: watch again
    if (const auto rc = AfterFailure("WatchRun", status, err)) return *rc;
  }
}

bool WatchCommand::ReadRunStream(v1::Run& run, grpc::Status& status, std::ostream& out) {
  v1::WatchRunRequest req;
  req.set_run_id(id_);
  req.set_min_interval_ms(interval_ms_);
  auto ctx = conn_->Context();
  if (max_wait_s_ > 0) {
    ctx->set_deadline(
        std::chrono::system_clock::now() +
        milliseconds(static_cast<long>(1000 * (max_wait_s_ - SecondsSince(start_))) + 1));
  }
  auto reader = conn_->stub().WatchRun(ctx.get(), req);
  bool terminal = false;
  while (reader->Read(&run)) {
    Reached();
    if (c_.json) {
      out << ToJson(run) << "\n" << std::flush;
    } else {
      display_->Show(RunLine(run));
    }
    if (Terminal(run.state())) terminal = true;
  }
  status = reader->Finish();
  return terminal;
}

int WatchCommand::RunEnded(const v1::Run& run, std::ostream& out, std::ostream& err) {
  display_->End();
  if (run.state() == v1::SUCCEEDED) {
    if (!c_.json) out << run.run_id() << " succeeded\n";
    return kExitOk;
  }
  err << "riser: " << run.run_id() << " " << StateName(run.state())
      << (run.error().empty() ? "" : ": " + run.error()) << "\n";
  return kExitFailed;
}

int WatchCommand::WatchEnsemble(std::ostream& out, std::ostream& err) {
  while (true) {
    v1::GetEnsembleRequest req;
    req.set_ensemble_id(id_);
    v1::Ensemble e;
    auto ctx = conn_->Context(Timeout(c_));
    const grpc::Status s = conn_->stub().GetEnsemble(ctx.get(), req, &e);
    if (!s.ok()) {
      if (const auto rc = AfterFailure("GetEnsemble", s, err)) return *rc;
      continue;
    }
    Reached();
    if (c_.json) {
      out << ToJson(e) << "\n" << std::flush;
    } else {
      display_->Show(EnsembleLine(e));
    }
    if (e.done()) return EnsembleEnded(e, out, err);
    if (TimedOut(err)) return kExitFailed;
    std::this_thread::sleep_for(milliseconds(interval_ms_));
  }
}

int WatchCommand::EnsembleEnded(const v1::Ensemble& e, std::ostream& out, std::ostream& err) {
  display_->End();
  if (e.succeeded() == e.total()) {
    if (!c_.json) out << e.ensemble_id() << ": all " << e.total() << " run(s) succeeded\n";
    return kExitOk;
  }
  err << "riser: " << e.ensemble_id() << " finished with " << e.failed() << " failed and "
      << e.cancelled() << " cancelled of " << e.total() << " run(s)\n";
  return kExitFailed;
}

void WatchCommand::Reached() {
  connected_ = true;
  lost_ = false;
}

std::optional<int> WatchCommand::AfterFailure(const std::string& rpc, const grpc::Status& s,
                                              std::ostream& err) {
  if (!connected_ || !rpc::IsTransient(s)) {
    display_->End();
    return RpcFailed(rpc, s, *conn_, err);
  }
  if (!lost_) {
    lost_ = true;
    lost_since_ = Clock::now();
    display_->End();
    err << rpc::FormatRpcError(rpc, s, conn_->config().address) << "; reconnecting\n";
  }
  if (SecondsSince(lost_since_) > reconnect_s_) {
    err << "riser: watch: gave up after " << reconnect_s_ << " s without the server\n";
    return kExitFailed;
  }
  std::this_thread::sleep_for(milliseconds(500));
  return std::nullopt;
}

bool WatchCommand::TimedOut(std::ostream& err) {
  if (max_wait_s_ > 0 && SecondsSince(start_) > max_wait_s_) {
    display_->End();
    err << "riser: watch " << id_ << ": still not finished after " << max_wait_s_ << " s\n";
    return true;
  }
  return false;
}

}  // namespace

std::unique_ptr<Command> NewWatchCommand() { return std::make_unique<WatchCommand>(); }

}  // namespace riser::client
