// `riser download ID -o FILE [--sweep-point K]`: a run's result HDF5 or an ensemble's average,
// verified by SHA-256.
#include <algorithm>
#include <chrono>
#include <filesystem>
#include <memory>
#include <ostream>
#include <string>

#include "client/command.h"
#include "client/command_list.h"
#include "client/connection.h"
#include "client/run_id_arg.h"
#include "rpc/file_transfer.h"

namespace riser::client {
namespace {

namespace v1 = riser::v1;

class DownloadCommand : public Command {
 public:
  void Register(CLI::App& app) override {
    sub_ = app.add_subcommand(
        "download", "Download a run's result HDF5 or an ensemble's average (verified by SHA-256)");
    sub_->add_option("ID", id_, "run-<n> or ens-<n>")->required();
    sub_->add_option("-o,--out", out_path_, "file to write")->required();
    sub_->add_option("--sweep-point", sweep_point_,
                     "for an ensemble: which sweep point's average (default 0)");
    AddConnectionFlags(sub_, c_, false);
  }
  int Run(std::ostream& out, std::ostream& err) override;

 private:
  void PrintWritten(const rpc::ReceiveResult& got, std::ostream& out) const;

  ConnectionFlags c_;
  std::string id_;
  std::string out_path_;
  std::uint32_t sweep_point_ = 0;
};

int DownloadCommand::Run(std::ostream& out, std::ostream& err) {
  const IdKind kind = IdKindOf(id_);
  if (kind == IdKind::kBad) return BadId(id_, err);
  const auto parent = std::filesystem::absolute(out_path_).parent_path();
  if (!std::filesystem::is_directory(parent)) {
    err << "riser: -o " << out_path_ << ": the folder " << parent.string() << " does not exist\n";
    return kExitBadInput;
  }
  auto r = Connect(c_, err);
  if (!r.conn) return r.exit_code;
  v1::DownloadResultRequest req;
  if (kind == IdKind::kRun) {
    req.set_run_id(id_);
  } else {
    req.set_ensemble_id(id_);
    req.set_sweep_point(sweep_point_);
  }
  auto ctx = r.conn->Context(std::max(Timeout(c_), std::chrono::milliseconds(600000)));
  auto reader = r.conn->stub().DownloadResult(ctx.get(), req);
  const rpc::ReceiveResult got = rpc::ReceiveFile(*reader, out_path_);
  if (!got.status.ok()) return RpcFailed("DownloadResult", got.status, *r.conn, err);
  if (!got.error.empty()) {
    err << "riser: DownloadResult: " << got.error << "; " << out_path_ << " not written\n";
    return kExitFailed;
  }
  PrintWritten(got, out);
  return kExitOk;
}

void DownloadCommand::PrintWritten(const rpc::ReceiveResult& got, std::ostream& out) const {
  if (c_.json) {
    out << "{\"id\": \"" << id_ << "\", \"path\": \"" << out_path_
        << "\", \"bytes\": " << got.digest.bytes << ", \"sha256\": \"" << got.digest.sha256
        << "\"}\n";
  } else {
    out << out_path_ << ": " << got.digest.bytes << " bytes, sha256 " << got.digest.sha256
        << " (verified)\n";
  }
}

}  // namespace

std::unique_ptr<Command> NewDownloadCommand() { return std::make_unique<DownloadCommand>(); }

}  // namespace riser::client
