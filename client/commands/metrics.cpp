// `riser metrics ID [--probe P] [--metric M] [--sweep-point K]`: the metric rows of the succeeded
// runs of a run or an ensemble, each with its probe's noise verdict.
#include <algorithm>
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

// The noise verdict of each (run, probe).
using NoiseVerdicts = std::map<std::pair<std::string, std::string>, bool>;

grpc::Status QueryAllMetrics(const rpc::Connection& conn, const ConnectionFlags& c,
                             v1::QueryMetricsRequest req, v1::QueryMetricsResponse* all) {
  req.set_page_size(10000);
  while (true) {
    v1::QueryMetricsResponse page;
    auto ctx = conn.Context(Timeout(c));
    const grpc::Status s = conn.stub().QueryMetrics(ctx.get(), req, &page);
    if (!s.ok()) return s;
    for (auto& row : *page.mutable_rows()) *all->add_rows() = std::move(row);
    if (page.next_page_token().empty()) return grpc::Status::OK;
    req.set_page_token(page.next_page_token());
  }
}

void CollectVerdicts(const v1::QueryMetricsResponse& rows, NoiseVerdicts& verdicts) {
  for (const auto& row : rows.rows()) {
    if (row.metric() == kNoiseMetric && !row.probe().empty()) {
      verdicts[{row.run_id(), row.probe()}] = row.value() != 0;
    }
  }
}

void PrintMetricsTable(const v1::QueryMetricsResponse& all, const NoiseVerdicts& verdicts, bool csv,
                       std::ostream& out) {
  Table t({"run", "sweep_point", "seed", "probe", "noise", "metric", "value"});
  bool any_noise = false;
  for (const auto& row : all.rows()) {
    std::string noise;
    if (const auto it = verdicts.find({row.run_id(), row.probe()}); it != verdicts.end()) {
      noise = it->second ? "yes" : "no";
      any_noise = true;
    }
    t.Add({row.run_id(), std::to_string(row.sweep_point()), std::to_string(row.seed()),
           CellOrDash(row.probe(), csv), CellOrDash(noise, csv), row.metric(),
           Num(row.value(), csv)});
  }
  t.Print(out, csv);
  if (any_noise && !csv) {
    out << "\nnoise: yes = the probe's cluster statistics are not distinguishable from its noise "
           "null model (docs/analysis.md)\n";
  }
}

class MetricsCommand : public Command {
 public:
  void Register(CLI::App& app) override {
    sub_ =
        app.add_subcommand("metrics", "Metric rows of the succeeded runs of a run or an ensemble");
    sub_->add_option("ID", id_, "ens-<n> or run-<n>")->required();
    sub_->add_option("--probe", probe_, "only this probe");
    sub_->add_option("--metric", metric_, "only this metric");
    sweep_opt_ = sub_->add_option("--sweep-point", sweep_point_, "only this sweep point");
    AddConnectionFlags(sub_, c_, true);
  }
  int Run(std::ostream& out, std::ostream& err) override;

 private:
  v1::QueryMetricsRequest Request(IdKind kind) const;

  ConnectionFlags c_;
  std::string id_;
  std::string probe_;
  std::string metric_;
  std::uint32_t sweep_point_ = 0;
  CLI::Option* sweep_opt_ = nullptr;  // given: only sweep_point_
};

v1::QueryMetricsRequest MetricsCommand::Request(IdKind kind) const {
  v1::QueryMetricsRequest req;
  if (kind == IdKind::kRun) {
    req.set_run_id(id_);
  } else {
    req.set_ensemble_id(id_);
  }
  req.set_probe(probe_);
  req.set_metric(metric_);
  if (*sweep_opt_) req.set_sweep_point(sweep_point_);
  return req;
}

int MetricsCommand::Run(std::ostream& out, std::ostream& err) {
  const IdKind kind = IdKindOf(id_);
  if (kind == IdKind::kBad) return BadId(id_, err);
  const v1::QueryMetricsRequest req = Request(kind);
  auto r = Connect(c_, err);
  if (!r.conn) return r.exit_code;
  v1::QueryMetricsResponse all;
  if (grpc::Status s = QueryAllMetrics(*r.conn, c_, req, &all); !s.ok()) {
    return RpcFailed("QueryMetrics", s, *r.conn, err);
  }
  if (c_.json) {
    out << ToJson(all) << "\n";
    return kExitOk;
  }
  if (all.rows().empty() && !c_.csv) {
    out << id_ << ": no metrics (yet): metrics appear as runs succeed\n";
    return kExitOk;
  }
  // The verdicts come from the rows fetched or, when --metric left them out and some row has a
  // probe, from a second query with the same filters.
  NoiseVerdicts verdicts;
  const bool any_probe = std::any_of(all.rows().begin(), all.rows().end(),
                                     [](const v1::MetricRow& row) { return !row.probe().empty(); });
  if (FilterDropsNoise(metric_) && any_probe) {
    v1::QueryMetricsRequest noise_req = req;
    noise_req.set_metric(kNoiseMetric);
    v1::QueryMetricsResponse noise_rows;
    if (grpc::Status s = QueryAllMetrics(*r.conn, c_, noise_req, &noise_rows); !s.ok()) {
      return RpcFailed("QueryMetrics", s, *r.conn, err);
    }
    CollectVerdicts(noise_rows, verdicts);
  } else {
    CollectVerdicts(all, verdicts);
  }
  PrintMetricsTable(all, verdicts, c_.csv, out);
  return kExitOk;
}

}  // namespace

std::unique_ptr<Command> NewMetricsCommand() { return std::make_unique<MetricsCommand>(); }

}  // namespace riser::client
