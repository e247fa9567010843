// `riser submit CASE [--set k=v ...] [--seeds N | --seed-list a,b] [--sweep path=v1,v2 ...]`:
// submits a case as an ensemble (seeds x sweep points) and prints its id and runs.
#include <cstdio>
#include <fstream>
#include <memory>
#include <ostream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "casespec/case_file.h"
#include "client/command.h"
#include "client/command_list.h"
#include "client/connection.h"
#include "client/format.h"

namespace riser::client {
namespace {

namespace v1 = riser::v1;

std::string RandomIdempotencyKey() {
  std::random_device device;
  std::string key = "riser-cli-";
  char hex[9];
  for (int i = 0; i < 4; ++i) {
    std::snprintf(hex, sizeof hex, "%08x", static_cast<unsigned>(device()));
    key += hex;
  }
  return key;
}

// Adds the axis of one --sweep path=v1,v2,... to `req`; false (with the reason on `err`) if
// `spec` is not of that form.
bool AddSweepAxis(const std::string& spec, v1::SubmitEnsembleRequest& req, std::ostream& err) {
  const auto bad = [&](const char* why) {
    err << "riser: --sweep '" << spec << "': " << why
        << " (expected path=v1,v2,..., e.g. --sweep gas.superficial_velocity_m_s=4.5,4.9)\n";
    return false;
  };
  const auto eq = spec.find('=');
  if (eq == std::string::npos || eq == 0) return bad("no field path before '='");
  auto* axis = req.add_sweep();
  axis->set_path(spec.substr(0, eq));
  std::stringstream values(spec.substr(eq + 1));
  std::string v;
  while (std::getline(values, v, ',')) {
    if (v.empty()) return bad("empty value");
    axis->add_values(v);
  }
  if (axis->values().empty()) return bad("no values after '='");
  return true;
}

class SubmitCommand : public Command {
 public:
  void Register(CLI::App& app) override;
  int Run(std::ostream& out, std::ostream& err) override;

 private:
  // The request of the parsed flags, or false (with the reason on `err`) for a bad --sweep.
  bool BuildRequest(v1::SubmitEnsembleRequest& req, std::ostream& err) const;

  ConnectionFlags c_;
  std::string case_path_;
  std::vector<std::string> overrides_;
  std::uint32_t seeds_ = 0;
  std::vector<std::uint64_t> seed_list_;
  std::vector<std::string> sweep_;
  std::string label_;
  std::uint32_t max_attempts_ = 0;
  std::string idempotency_key_;
};

void SubmitCommand::Register(CLI::App& app) {
  sub_ = app.add_subcommand("submit",
                            "Submit a case as an ensemble (seeds x sweep points) to riser-server");
  sub_->add_option("CASE", case_path_, "case file in protobuf text format")->required();
  sub_->add_option("--set", overrides_, "override a scalar field: path.to.field=value")->take_all();
  auto* seeds = sub_->add_option("--seeds", seeds_,
                                 "number of seeds: derived from the case's seed (default 1)")
                    ->check(CLI::PositiveNumber);
  sub_->add_option("--seed-list", seed_list_, "explicit seeds, comma-separated")
      ->delimiter(',')
      ->excludes(seeds);
  sub_->add_option("--sweep", sweep_,
                   "sweep a field: path=v1,v2,... (repeat for a Cartesian product)")
      ->allow_extra_args(false);
  sub_->add_option("--label", label_, "free text shown by `riser status`");
  sub_->add_option("--max-attempts", max_attempts_,
                   "attempts per run before it fails (default 3, at most 20)")
      ->check(CLI::Range(1u, 20u));
  sub_->add_option("--idempotency-key", idempotency_key_,
                   "a resubmission with the same key returns the first ensemble");
  AddConnectionFlags(sub_, c_, false);
}

bool SubmitCommand::BuildRequest(v1::SubmitEnsembleRequest& req, std::ostream& err) const {
  {
    std::ifstream in(case_path_, std::ios::binary);
    std::ostringstream text;
    text << in.rdbuf();
    req.set_case_textproto(text.str());
  }
  for (const auto& o : overrides_) req.add_overrides(o);
  if (!seed_list_.empty()) {
    for (auto s : seed_list_) req.mutable_seed_list()->add_seeds(s);
  } else {
    req.set_seed_count(seeds_ > 0 ? seeds_ : 1);
  }
  for (const auto& spec : sweep_) {
    if (!AddSweepAxis(spec, req, err)) return false;
  }
  req.set_max_attempts(max_attempts_);
  req.set_label(label_);
  // Without --idempotency-key the CLI makes one (128 random bits), so that the channel's retry of
  // an UNAVAILABLE submission (rpc/channel.h) can never queue the ensemble twice.
  req.set_idempotency_key(idempotency_key_.empty() ? RandomIdempotencyKey() : idempotency_key_);
  return true;
}

int SubmitCommand::Run(std::ostream& out, std::ostream& err) {
  // Parse locally first: malformed text and bad overrides are reported against the user's file.
  const auto read = casespec::ReadCaseWithOverrides(case_path_, overrides_);
  if (!read.ok()) {
    for (const auto& e : read.errors) err << e.ToString() << "\n";
    err << case_path_ << ": " << read.errors.size() << " error(s) reading the case\n";
    return kExitBadInput;
  }
  v1::SubmitEnsembleRequest req;
  if (!BuildRequest(req, err)) return kExitBadInput;
  auto r = Connect(c_, err);
  if (!r.conn) return r.exit_code;
  v1::SubmitEnsembleResponse resp;
  auto ctx = r.conn->Context(Timeout(c_));
  const grpc::Status s = r.conn->stub().SubmitEnsemble(ctx.get(), req, &resp);
  if (!s.ok()) {
    if (s.error_code() == grpc::StatusCode::INVALID_ARGUMENT) {
      err << case_path_ << ": the server refused the case:\n";
    }
    return RpcFailed("SubmitEnsemble", s, *r.conn, err);
  }
  if (c_.json) {
    out << ToJson(resp) << "\n";
    return kExitOk;
  }
  out << resp.ensemble_id() << ": " << (resp.existing() ? "already submitted, " : "queued ")
      << resp.run_ids_size() << " run(s) of case '" << read.value.name() << "' (sha256 "
      << resp.case_sha256().substr(0, 12) << "):";
  for (const auto& id : resp.run_ids()) out << " " << id;
  out << "\nwatch with: riser watch " << resp.ensemble_id() << "\n";
  return kExitOk;
}

}  // namespace

std::unique_ptr<Command> NewSubmitCommand() { return std::make_unique<SubmitCommand>(); }

}  // namespace riser::client
