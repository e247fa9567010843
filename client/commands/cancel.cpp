// `riser cancel ID`: cancels a run, or every unfinished run of an ensemble.
#include <memory>
#include <ostream>
#include <string>

#include "client/command.h"
#include "client/command_list.h"
#include "client/connection.h"
#include "client/format.h"
#include "client/run_id_arg.h"

namespace riser::client {
namespace {

namespace v1 = riser::v1;

class CancelCommand : public Command {
 public:
  void Register(CLI::App& app) override {
    sub_ = app.add_subcommand("cancel", "Cancel a run, or every unfinished run of an ensemble");
    sub_->add_option("ID", id_, "ens-<n> or run-<n>")->required();
    AddConnectionFlags(sub_, c_, false);
  }
  int Run(std::ostream& out, std::ostream& err) override;

 private:
  int CancelRun(const rpc::Connection& conn, std::ostream& out, std::ostream& err) const;
  int CancelEnsemble(const rpc::Connection& conn, std::ostream& out, std::ostream& err) const;

  ConnectionFlags c_;
  std::string id_;
};

int CancelCommand::Run(std::ostream& out, std::ostream& err) {
  const IdKind kind = IdKindOf(id_);
  if (kind == IdKind::kBad) return BadId(id_, err);
  auto r = Connect(c_, err);
  if (!r.conn) return r.exit_code;
  if (kind == IdKind::kRun) return CancelRun(*r.conn, out, err);
  return CancelEnsemble(*r.conn, out, err);
}

int CancelCommand::CancelRun(const rpc::Connection& conn, std::ostream& out,
                             std::ostream& err) const {
  auto ctx = conn.Context(Timeout(c_));
  v1::CancelRunRequest req;
  req.set_run_id(id_);
  v1::Run run;
  const grpc::Status s = conn.stub().CancelRun(ctx.get(), req, &run);
  if (!s.ok()) return RpcFailed("CancelRun", s, conn, err);
  if (c_.json) {
    out << ToJson(run) << "\n";
  } else {
    out << run.run_id() << ": " << StateName(run.state())
        << (run.state() == v1::CANCELLED ? "" : " (its worker is told to stop)") << "\n";
  }
  return kExitOk;
}

int CancelCommand::CancelEnsemble(const rpc::Connection& conn, std::ostream& out,
                                  std::ostream& err) const {
  auto ctx = conn.Context(Timeout(c_));
  v1::CancelEnsembleRequest req;
  req.set_ensemble_id(id_);
  v1::Ensemble e;
  const grpc::Status s = conn.stub().CancelEnsemble(ctx.get(), req, &e);
  if (!s.ok()) return RpcFailed("CancelEnsemble", s, conn, err);
  if (c_.json) {
    out << ToJson(e) << "\n";
  } else {
    out << e.ensemble_id() << ": cancelled; " << Counts(e) << "\n";
  }
  return kExitOk;
}

}  // namespace

std::unique_ptr<Command> NewCancelCommand() { return std::make_unique<CancelCommand>(); }

}  // namespace riser::client
