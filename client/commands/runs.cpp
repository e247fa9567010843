// `riser runs [--ensemble ens-<n>] [--state S ...]`: lists runs, oldest first.
#include <algorithm>
#include <cctype>
#include <memory>
#include <ostream>
#include <string>
#include <vector>

#include "client/command.h"
#include "client/command_list.h"
#include "client/connection.h"
#include "client/format.h"
#include "client/run_id_arg.h"

namespace riser::client {
namespace {

namespace v1 = riser::v1;

class RunsCommand : public Command {
 public:
  void Register(CLI::App& app) override {
    sub_ = app.add_subcommand("runs", "List runs, oldest first");
    sub_->add_option("--ensemble", ensemble_, "only the runs of this ensemble");
    sub_->add_option("--state", states_, "only runs in this state (repeatable)")
        ->allow_extra_args(false);
    AddConnectionFlags(sub_, c_, true);
  }
  int Run(std::ostream& out, std::ostream& err) override;

 private:
  // The request of --ensemble and --state, or false (with the reason on `err`).
  bool BuildRequest(v1::ListRunsRequest& req, std::ostream& err) const;

  ConnectionFlags c_;
  std::string ensemble_;
  std::vector<std::string> states_;
};

bool RunsCommand::BuildRequest(v1::ListRunsRequest& req, std::ostream& err) const {
  if (!ensemble_.empty()) {
    if (IdKindOf(ensemble_) != IdKind::kEnsemble) {
      BadId(ensemble_, err, "ens-<n>");
      return false;
    }
    req.set_ensemble_id(ensemble_);
  }
  for (const auto& name : states_) {
    std::string upper = name;
    std::transform(upper.begin(), upper.end(), upper.begin(),
                   [](unsigned char ch) { return static_cast<char>(std::toupper(ch)); });
    v1::RunState st;
    if (!v1::RunState_Parse(upper, &st) || st == v1::RUN_STATE_UNSPECIFIED) {
      err << "riser: --state " << name
          << ": not a run state (QUEUED, LEASED, RUNNING, SUCCEEDED, FAILED, CANCELLED)\n";
      return false;
    }
    req.add_states(st);
  }
  return true;
}

int RunsCommand::Run(std::ostream& out, std::ostream& err) {
  v1::ListRunsRequest req;
  if (!BuildRequest(req, err)) return kExitBadInput;
  auto r = Connect(c_, err);
  if (!r.conn) return r.exit_code;
  v1::ListRunsResponse all;
  const grpc::Status s = ListAllRuns(*r.conn, c_, req, &all);
  if (!s.ok()) return RpcFailed("ListRuns", s, *r.conn, err);
  if (c_.json) {
    out << ToJson(all) << "\n";
    return kExitOk;
  }
  Table t({"run", "ensemble", "index", "sweep", "seed", "state", "attempts", "progress", "worker",
           "created"});
  for (const auto& run : all.runs()) {
    t.Add({run.run_id(), run.ensemble_id(), std::to_string(run.index()), SweepText(run.sweep()),
           std::to_string(run.seed()), StateName(run.state()),
           std::to_string(run.attempts_used()) + "/" + std::to_string(run.max_attempts()),
           Num(100 * Fraction(run.progress()), c_.csv) + (c_.csv ? "" : "%"), run.worker_id(),
           FormatTime(run.created_unix_ms())});
  }
  t.Print(out, c_.csv);
  return kExitOk;
}

}  // namespace

std::unique_ptr<Command> NewRunsCommand() { return std::make_unique<RunsCommand>(); }

}  // namespace riser::client
