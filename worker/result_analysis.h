// What a riser run's result derives from the sampled signals, computed apart from writing it:
// the probes' counting noise and the analysis of their eps_s with the noise null model
// (analysis/signal_analysis.h, docs/analysis.md), the axial pressure profiles and the mass
// balance's checks. worker/result_writer.h writes these under the names docs/report.md lists.
#pragma once

#include <optional>
#include <vector>

#include "analysis/signal_analysis.h"
#include "solver/case_params.h"
#include "solver/riser_sampler.h"
#include "solver/riser_simulation.h"

namespace riser::worker {

// One probe: its parcel counts against their Poisson floor, and the analysis of its eps_s.
struct ProbeAnalysis {
  double mean_parcels = 0;
  double poisson_variance_parcels = 0;  // the counting floor: mean of parcels_poisson_var
  double effective_parcels = 0;         // mean^2 / floor (0 without a floor)
  double poisson_variance_eps_s = 0;    // the floor in eps_s (solver::CountingVarianceOfEpsS)
  double variance_parcels = 0;
  double variance_eps_s = 0;
  double dispersion_index = 0;  // variance_parcels / floor (0 without a floor)
  // Clusters, spectra and wavelet of eps_s; absent for a record of fewer than 2 samples.
  std::optional<analysis::SignalAnalysis> signal;
};

struct RiserAnalysis {
  std::vector<double> p_axial;         // lateral mean of the mean gas pressure per row
  std::vector<double> p_axial_weight;  // the weight of gas and solids above each row centre
  double mass_in_domain_from_eps_s_kg = 0;
  double gs_out_kg_m2_s = 0;          // solids flux out of the top
  std::vector<ProbeAnalysis> probes;  // in the order of sampler.probes()
};

ProbeAnalysis AnalyzeProbe(const solver::CaseParams& p, const solver::ProbeSignal& probe);

RiserAnalysis AnalyzeRiser(const solver::CaseParams& p, const solver::RiserSimulation& sim,
                           const solver::RiserSampler& sampler);

}  // namespace riser::worker
