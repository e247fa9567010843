// `riser ensemble ens-<n> [--probe P] [--metric M]`: statistics over the seeds (n, mean, std,
// 95% CI) per sweep point, probe and metric, each with how many runs were noise-dominated.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <memory>
#include <ostream>
#include <string>
#include <utility>

#include "client/command.h"
#include "client/command_list.h"
#include "client/connection.h"
#include "client/format.h"
#include "client/noise_metric.h"
#include "client/run_id_arg.h"

namespace riser::client {
namespace {

namespace v1 = riser::v1;

// "k/n" per (sweep point, probe): k of the n runs flagged noise_dominated (k = mean x n,
// rounded).
using NoiseCounts = std::map<std::pair<std::uint32_t, std::string>, std::string>;

void CollectNoiseCounts(const v1::EnsembleStats& answer, NoiseCounts& counts) {
  for (const auto& m : answer.stats()) {
    if (m.metric() != kNoiseMetric || m.probe().empty()) continue;
    const long flagged = std::lround(m.mean() * m.n());
    counts[{m.sweep_point(), m.probe()}] = std::to_string(flagged) + "/" + std::to_string(m.n());
  }
}

void PrintStatsTable(const v1::EnsembleStats& stats, const NoiseCounts& counts, bool csv,
                     std::ostream& out) {
  if (!csv) {
    const auto& e = stats.ensemble();
    out << e.ensemble_id() << " '" << e.case_name() << "': " << Counts(e)
        << (e.done() ? "" : " (statistics are partial: n counts the runs so far)") << "\n\n";
  }
  Table t({"sweep_point", "sweep", "probe", "noise", "metric", "n", "mean", "std", "ci95_low",
           "ci95_high"});
  bool any_noise = false;
  for (const auto& m : stats.stats()) {
    std::string noise;
    if (const auto it = counts.find({m.sweep_point(), m.probe()}); it != counts.end()) {
      noise = it->second;
      any_noise = true;
    }
    t.Add({std::to_string(m.sweep_point()), SweepText(m.sweep()), CellOrDash(m.probe(), csv),
           CellOrDash(noise, csv), m.metric(), std::to_string(m.n()), Num(m.mean(), csv),
           Num(m.stddev(), csv), Num(m.ci95_low(), csv), Num(m.ci95_high(), csv)});
  }
  t.Print(out, csv);
  if (any_noise && !csv) {
    out << "\nnoise: k/n = in k of the n runs the probe's cluster statistics are not "
           "distinguishable from its noise null model (docs/analysis.md)\n";
  }
}

class EnsembleCommand : public Command {
 public:
  void Register(CLI::App& app) override {
    sub_ = app.add_subcommand(
        "ensemble",
        "Statistics over the seeds: n, mean, std, 95% CI per sweep point, probe, metric");
    sub_->add_option("ID", id_, "ens-<n>")->required();
    sub_->add_option("--probe", probe_, "only this probe");
    sub_->add_option("--metric", metric_, "only this metric");
    AddConnectionFlags(sub_, c_, true);
  }
  int Run(std::ostream& out, std::ostream& err) override;

 private:
  ConnectionFlags c_;
  std::string id_;
  std::string probe_;
  std::string metric_;
};

int EnsembleCommand::Run(std::ostream& out, std::ostream& err) {
  if (IdKindOf(id_) != IdKind::kEnsemble) return BadId(id_, err, "ens-<n>");
  auto r = Connect(c_, err);
  if (!r.conn) return r.exit_code;
  v1::GetEnsembleStatsRequest req;
  req.set_ensemble_id(id_);
  req.set_probe(probe_);
  req.set_metric(metric_);
  v1::EnsembleStats stats;
  auto ctx = r.conn->Context(Timeout(c_));
  const grpc::Status s = r.conn->stub().GetEnsembleStats(ctx.get(), req, &stats);
  if (!s.ok()) return RpcFailed("GetEnsembleStats", s, *r.conn, err);
  if (c_.json) {
    out << ToJson(stats) << "\n";
    return kExitOk;
  }
  // The counts come from the statistics fetched or, when --metric left them out and some row has
  // a probe, from a second call with the same probe filter.
  NoiseCounts counts;
  const bool any_probe = std::any_of(stats.stats().begin(), stats.stats().end(),
                                     [](const v1::MetricStats& m) { return !m.probe().empty(); });
  if (FilterDropsNoise(metric_) && any_probe) {
    v1::GetEnsembleStatsRequest noise_req = req;
    noise_req.set_metric(kNoiseMetric);
    v1::EnsembleStats noise_stats;
    auto noise_ctx = r.conn->Context(Timeout(c_));
    const grpc::Status ns =
        r.conn->stub().GetEnsembleStats(noise_ctx.get(), noise_req, &noise_stats);
    if (!ns.ok()) return RpcFailed("GetEnsembleStats", ns, *r.conn, err);
    CollectNoiseCounts(noise_stats, counts);
  } else {
    CollectNoiseCounts(stats, counts);
  }
  PrintStatsTable(stats, counts, c_.csv, out);
  return kExitOk;
}

}  // namespace

std::unique_ptr<Command> NewEnsembleCommand() { return std::make_unique<EnsembleCommand>(); }

}  // namespace riser::client
