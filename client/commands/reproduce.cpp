// `riser reproduce FILE.h5 [--threads N] [--jobs N] [--out FILE] [--quiet]`: re-runs a stored
// result (or an ensemble average's members) from what the file holds and compares bit for bit.
// Exit 0 identical, 1 differs (naming the first differing dataset), 2 not a riser result or
// another solver version, 3 the re-run failed.
#include <memory>
#include <ostream>
#include <string>

#include "client/command.h"
#include "client/command_list.h"
#include "worker/reproduce.h"

namespace riser::client {
namespace {

class ReproduceCommand : public Command {
 public:
  void Register(CLI::App& app) override {
    sub_ = app.add_subcommand(
        "reproduce",
        "Re-run a result (or an ensemble average's members) from its own file and compare the "
        "bits: exit 0 identical, 1 differs, 2 not a riser result or another solver version");
    sub_->add_option("FILE", o_.path, "a run's result HDF5 or an ensemble average")->required();
    sub_->add_option("--threads", o_.threads, "OpenMP threads of each re-run (default 1)");
    sub_->add_option("--jobs", o_.jobs, "an ensemble's members re-run at once (default 1)");
    sub_->add_option("--out", o_.out_path,
                     "keep the re-run's result here (default: a temporary file, removed)");
    sub_->add_flag("--quiet", quiet_, "no progress on stderr");
  }
  int Run(std::ostream& out, std::ostream& err) override {
    o_.progress = !quiet_;
    return worker::Reproduce(o_, out, err);
  }

 private:
  worker::ReproduceOptions o_;
  bool quiet_ = false;
};

}  // namespace

std::unique_ptr<Command> NewReproduceCommand() { return std::make_unique<ReproduceCommand>(); }

}  // namespace riser::client
