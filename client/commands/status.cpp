// `riser status [ID]`: a run or an ensemble in detail, or (no ID) the recent ensembles and the
// active runs.
#include <algorithm>
#include <map>
#include <memory>
#include <ostream>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "client/command.h"
#include "client/command_list.h"
#include "client/connection.h"
#include "client/format.h"
#include "client/run_id_arg.h"

namespace riser::client {
namespace {

namespace v1 = riser::v1;

void PrintRunProgress(const v1::Run& r, std::ostream& out) {
  const auto& p = r.progress();
  out << "progress: " << Num(100 * Fraction(p), false) << "%  t = " << Num(p.sim_time_s(), false)
      << " / " << Num(p.end_time_s(), false) << " s, step " << p.step() << ", "
      << Num(p.steps_per_s(), false) << " steps/s";
  if (!Terminal(r.state())) out << ", eta " << FormatDuration(p.eta_s());
  out << "\n";
}

void PrintRun(const v1::Run& r, std::ostream& out) {
  out << r.run_id() << "  " << StateName(r.state())
      << (r.cancel_requested() ? " (cancel asked)" : "") << "  ensemble " << r.ensemble_id()
      << "  index " << r.index() << " (sweep point " << r.sweep_point() << ", seed index "
      << r.seed_index() << ")  seed " << r.seed() << "\n";
  if (!r.sweep().empty()) out << "sweep: " << SweepText(r.sweep()) << "\n";
  out << "created " << FormatTime(r.created_unix_ms());
  if (r.finished_unix_ms() > 0) out << ", finished " << FormatTime(r.finished_unix_ms());
  out << "\n";
  if (r.has_progress() && (r.progress().step() > 0 || r.progress().end_time_s() > 0)) {
    PrintRunProgress(r, out);
  }
  if (!r.worker_id().empty() && !Terminal(r.state())) {
    out << "worker: " << r.worker_id() << ", lease until " << FormatTime(r.lease_expires_unix_ms())
        << "\n";
  }
  out << "attempts: " << r.attempts_used() << " of " << r.max_attempts() << "\n";
  for (const auto& a : r.attempts()) {
    out << "  #" << a.number() << " " << (a.worker_id().empty() ? "-" : a.worker_id()) << "  "
        << FormatTime(a.started_unix_ms()) << " .. " << FormatTime(a.ended_unix_ms()) << "  "
        << (a.outcome().empty() ? "running" : a.outcome()) << "\n";
  }
  if (r.state() == v1::SUCCEEDED) {
    out << "result: " << r.result_bytes() << " bytes, sha256 " << r.result_sha256() << "\n";
  }
  if (!r.error().empty()) out << "error: " << r.error() << "\n";
}

void PrintEnsemble(const v1::Ensemble& e, std::ostream& out) {
  out << e.ensemble_id() << (e.label().empty() ? "" : "  '" + e.label() + "'") << "  case '"
      << e.case_name() << "' (sha256 " << e.case_sha256().substr(0, 12) << ")  created "
      << FormatTime(e.created_unix_ms()) << "\n";
  for (const auto& axis : e.sweep()) {
    out << "sweep: " << axis.path() << " =";
    for (const auto& v : axis.values()) out << " " << v;
    out << "\n";
  }
  out << e.seed_count() << " seed(s) x " << e.sweep_points() << " sweep point(s) = " << e.total()
      << " run(s): " << Counts(e) << (e.done() ? "  [done]" : "") << "\n";
  if (e.has_average())
    out << "ensemble average: download with `riser download " << e.ensemble_id() << " -o FILE`\n";
}

// What the summary shows: the runs, the recent ensembles, the active runs, counts by state.
struct Summary {
  v1::ListRunsResponse all;
  std::vector<v1::Ensemble> ensembles;
  std::vector<const v1::Run*> active;
  std::map<v1::RunState, int> by_state;
};

// The ids of the 10 most recent ensembles (ids grow with submission), newest first.
std::vector<std::string> RecentEnsembles(const v1::ListRunsResponse& all) {
  std::vector<std::string> ensembles;
  std::set<std::string> seen;
  for (int k = all.runs_size() - 1; k >= 0 && ensembles.size() < 10; --k) {
    const auto& id = all.runs(k).ensemble_id();
    if (seen.insert(id).second) ensembles.push_back(id);
  }
  const auto number = [](const std::string& id) {
    return store::ParseEnsembleName(id).value_or(0);
  };
  std::sort(ensembles.begin(), ensembles.end(),
            [&](const std::string& x, const std::string& y) { return number(x) > number(y); });
  return ensembles;
}

void PrintSummaryJson(const Summary& s, std::ostream& out) {
  out << "{\"ensembles\": [";
  for (std::size_t k = 0; k < s.ensembles.size(); ++k) {
    out << (k ? ", " : "") << ToJson(s.ensembles[k]);
  }
  out << "], \"active_runs\": [";
  for (std::size_t k = 0; k < s.active.size(); ++k) out << (k ? ", " : "") << ToJson(*s.active[k]);
  out << "], \"runs_by_state\": {";
  bool first = true;
  for (const auto& [state, n] : s.by_state) {
    out << (first ? "" : ", ") << "\"" << StateName(state) << "\": " << n;
    first = false;
  }
  out << "}}\n";
}

void PrintSummaryTables(const Summary& s, bool csv, std::ostream& out) {
  out << s.all.runs_size() << " run(s):";
  for (const auto& [state, n] : s.by_state) out << " " << StateName(state) << " " << n;
  out << "\n\n";
  Table t({"ensemble", "label", "case", "created", "runs", "queued", "running", "succeeded",
           "failed", "cancelled", "done"});
  for (const auto& e : s.ensembles) {
    t.Add({e.ensemble_id(), e.label(), e.case_name(), FormatTime(e.created_unix_ms()),
           std::to_string(e.total()), std::to_string(e.queued()), std::to_string(e.running()),
           std::to_string(e.succeeded()), std::to_string(e.failed()), std::to_string(e.cancelled()),
           e.done() ? "yes" : "no"});
  }
  t.Print(out, csv);
  if (s.active.empty() || csv) return;
  out << "\n";
  Table a({"run", "ensemble", "state", "worker", "progress", "eta"});
  for (const auto* r : s.active) {
    a.Add({r->run_id(), r->ensemble_id(), StateName(r->state()), r->worker_id(),
           Num(100 * Fraction(r->progress()), false) + "%", FormatDuration(r->progress().eta_s())});
  }
  a.Print(out, false);
}

int PrintSummary(const ConnectionFlags& c, const rpc::Connection& conn, std::ostream& out,
                 std::ostream& err) {
  Summary s;
  const grpc::Status ls = ListAllRuns(conn, c, v1::ListRunsRequest(), &s.all);
  if (!ls.ok()) return RpcFailed("ListRuns", ls, conn, err);
  for (const auto& id : RecentEnsembles(s.all)) {
    v1::GetEnsembleRequest req;
    req.set_ensemble_id(id);
    v1::Ensemble e;
    auto ctx = conn.Context(Timeout(c));
    const grpc::Status es = conn.stub().GetEnsemble(ctx.get(), req, &e);
    if (!es.ok()) return RpcFailed("GetEnsemble", es, conn, err);
    s.ensembles.push_back(std::move(e));
  }
  for (const auto& r : s.all.runs()) {
    ++s.by_state[r.state()];
    if (r.state() == v1::LEASED || r.state() == v1::RUNNING) s.active.push_back(&r);
  }
  if (c.json) {
    PrintSummaryJson(s, out);
  } else if (s.all.runs().empty()) {
    out << "no runs yet (submit one with `riser submit CASE`)\n";
  } else {
    PrintSummaryTables(s, c.csv, out);
  }
  return kExitOk;
}

class StatusCommand : public Command {
 public:
  void Register(CLI::App& app) override {
    sub_ = app.add_subcommand(
        "status",
        "A run or an ensemble in detail, or (no ID) the recent ensembles and active runs");
    sub_->add_option("ID", id_, "ens-<n> or run-<n>");
    AddConnectionFlags(sub_, c_, true);
  }
  int Run(std::ostream& out, std::ostream& err) override;

 private:
  int ShowRun(const rpc::Connection& conn, std::ostream& out, std::ostream& err) const;
  int ShowEnsemble(const rpc::Connection& conn, std::ostream& out, std::ostream& err) const;

  ConnectionFlags c_;
  std::string id_;
};

int StatusCommand::Run(std::ostream& out, std::ostream& err) {
  const IdKind kind = id_.empty() ? IdKind::kBad : IdKindOf(id_);
  if (!id_.empty() && kind == IdKind::kBad) return BadId(id_, err);
  auto r = Connect(c_, err);
  if (!r.conn) return r.exit_code;
  if (id_.empty()) return PrintSummary(c_, *r.conn, out, err);
  if (kind == IdKind::kRun) return ShowRun(*r.conn, out, err);
  return ShowEnsemble(*r.conn, out, err);
}

int StatusCommand::ShowRun(const rpc::Connection& conn, std::ostream& out,
                           std::ostream& err) const {
  auto ctx = conn.Context(Timeout(c_));
  v1::GetRunRequest req;
  req.set_run_id(id_);
  v1::Run run;
  const grpc::Status s = conn.stub().GetRun(ctx.get(), req, &run);
  if (!s.ok()) return RpcFailed("GetRun", s, conn, err);
  if (c_.json) {
    out << ToJson(run) << "\n";
  } else {
    PrintRun(run, out);
  }
  return kExitOk;
}

int StatusCommand::ShowEnsemble(const rpc::Connection& conn, std::ostream& out,
                                std::ostream& err) const {
  auto ctx = conn.Context(Timeout(c_));
  v1::GetEnsembleRequest req;
  req.set_ensemble_id(id_);
  v1::Ensemble e;
  const grpc::Status s = conn.stub().GetEnsemble(ctx.get(), req, &e);
  if (!s.ok()) return RpcFailed("GetEnsemble", s, conn, err);
  if (c_.json) {
    out << ToJson(e) << "\n";
  } else {
    PrintEnsemble(e, out);
  }
  return kExitOk;
}

}  // namespace

std::unique_ptr<Command> NewStatusCommand() { return std::make_unique<StatusCommand>(); }

}  // namespace riser::client
