// The metric rows a worker uploads with a result: read back from the result HDF5, so what the
// server stores is exactly what the file says.
#pragma once

#include <string>
#include <vector>

#include "riser/v1/service.pb.h"

namespace riser::worker {

// Metric rows (probe, metric, value; run, ensemble, sweep point and seed left empty) of a result:
//  - run level (probe ""): "wall_time_s" and "steps" (root attributes); for the riser scene also
//    "mass_balance_error" ((in - out_top - out_bottom - inside) / in, 0 when nothing entered) and
//    "gs_out_kg_m2_s" from /mass_balance;
//  - per probe of /clusters: "count", "time_fraction", "frequency_hz", "mean_duration_s",
//    "mean_eps_s_in_cluster", "threshold"; the noise null model: "noise_dominated" (1 or 0),
//    "null_time_fraction", "null_frequency_hz", "null_mean_duration_s", "dispersion_index";
//    "dominant_hz" and "periodogram_dominant_hz" from /spectra where the peak is significant;
//    "wavelet_cluster_hz" from /wavelet where there is a cluster band; "mean_eps_s" and
//    "std_eps_s" (sample standard deviation) of /probes/<probe>/eps_s; "mean_parcels" and
//    "effective_parcels" (parcels per sample, and independent parcels per sample) of the probe.
// Throws store::H5Error when the file cannot be read or lacks a root attribute.
std::vector<riser::v1::MetricRow> MetricsFromResult(const std::string& path);

}  // namespace riser::worker
