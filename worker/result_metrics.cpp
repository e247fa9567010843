#include "worker/result_metrics.h"

#include "analysis/statistics.h"
#include "store/h5_file.h"

namespace riser::worker {
namespace {

void Add(std::vector<riser::v1::MetricRow>& rows, const std::string& probe,
         const std::string& metric, double value) {
  riser::v1::MetricRow row;
  row.set_probe(probe);
  row.set_metric(metric);
  row.set_value(value);
  rows.push_back(std::move(row));
}

}  // namespace

std::vector<riser::v1::MetricRow> MetricsFromResult(const std::string& path) {
  const store::H5Reader r(path);
  std::vector<riser::v1::MetricRow> rows;
  Add(rows, "", "wall_time_s", r.ReadDoubleAttribute("/", "wall_time_s"));
  Add(rows, "", "steps", static_cast<double>(r.ReadIntAttribute("/", "steps")));
  if (r.Exists("/mass_balance")) {
    const double in = r.ReadDoubleAttribute("/mass_balance", "mass_in_kg");
    const double out = r.ReadDoubleAttribute("/mass_balance", "mass_out_top_kg") +
                       r.ReadDoubleAttribute("/mass_balance", "mass_out_bottom_kg");
    const double inside = r.ReadDoubleAttribute("/mass_balance", "mass_in_domain_kg");
    Add(rows, "", "mass_balance_error", in > 0 ? (in - out - inside) / in : 0.0);
    Add(rows, "", "gs_out_kg_m2_s", r.ReadDoubleAttribute("/mass_balance", "gs_out_kg_m2_s"));
  }
  if (!r.Exists("/clusters")) return rows;
  for (const std::string& probe : r.ListGroup("/clusters")) {
    const std::string c = "/clusters/" + probe;
    Add(rows, probe, "count", static_cast<double>(r.ReadIntAttribute(c, "count")));
    for (const char* name : {"time_fraction", "frequency_hz", "mean_duration_s",
                             "mean_eps_s_in_cluster", "threshold"}) {
      Add(rows, probe, name, r.ReadDoubleAttribute(c, name));
    }
    if (r.Exists("/spectra/" + probe)) {
      Add(rows, probe, "dominant_hz", r.ReadDoubleAttribute("/spectra/" + probe, "dominant_hz"));
    }
    if (r.Exists("/wavelet/" + probe)) {
      Add(rows, probe, "wavelet_cluster_hz",
          r.ReadDoubleAttribute("/wavelet/" + probe, "cluster_frequency_hz"));
    }
    const std::string signal = "/probes/" + probe + "/eps_s";
    if (r.Exists(signal)) {
      const auto s = analysis::Summarize(r.ReadVector(signal));
      Add(rows, probe, "mean_eps_s", s.mean);
      Add(rows, probe, "std_eps_s", s.stddev);
    }
  }
  return rows;
}

}  // namespace riser::worker
