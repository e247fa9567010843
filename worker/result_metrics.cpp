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
    // The noise null model and the verdict (results written before it have none).
    if (r.HasAttribute(c, "noise_dominated")) {
      Add(rows, probe, "noise_dominated",
          static_cast<double>(r.ReadIntAttribute(c, "noise_dominated")));
      for (const char* name : {"null_time_fraction", "null_frequency_hz", "null_mean_duration_s",
                               "dispersion_index"}) {
        Add(rows, probe, name, r.ReadDoubleAttribute(c, name));
      }
    }
    const std::string sg = "/spectra/" + probe;
    // Dominant frequencies only where the peak is significant (the attribute is absent else).
    if (r.Exists(sg) && r.HasAttribute(sg, "dominant_hz")) {
      Add(rows, probe, "dominant_hz", r.ReadDoubleAttribute(sg, "dominant_hz"));
    }
    if (r.Exists(sg) && r.HasAttribute(sg, "periodogram_dominant_hz")) {
      Add(rows, probe, "periodogram_dominant_hz",
          r.ReadDoubleAttribute(sg, "periodogram_dominant_hz"));
    }
    const std::string wg = "/wavelet/" + probe;
    if (r.Exists(wg) && r.HasAttribute(wg, "cluster_frequency_hz")) {
      Add(rows, probe, "wavelet_cluster_hz", r.ReadDoubleAttribute(wg, "cluster_frequency_hz"));
    }
    const std::string signal = "/probes/" + probe + "/eps_s";
    if (r.Exists(signal)) {
      const auto s = analysis::Summarize(r.ReadVector(signal));
      Add(rows, probe, "mean_eps_s", s.mean);
      Add(rows, probe, "std_eps_s", s.stddev);
    }
    const std::string pg = "/probes/" + probe;
    if (r.Exists(pg) && r.HasAttribute(pg, "mean_parcels")) {
      Add(rows, probe, "mean_parcels", r.ReadDoubleAttribute(pg, "mean_parcels"));
      Add(rows, probe, "effective_parcels", r.ReadDoubleAttribute(pg, "effective_parcels"));
    }
  }
  return rows;
}

}  // namespace riser::worker
