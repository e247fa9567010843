#include "worker/result_analysis.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "analysis/statistics.h"
#include "solver/porosity.h"

namespace riser::worker {
namespace {

double Variance(const std::vector<double>& v) {
  const auto s = analysis::Summarize(v);
  return s.stddev * s.stddev;
}

double Mean(const std::vector<double>& v) { return analysis::Summarize(v).mean; }

// The lateral mean of a row-major field per row.
std::vector<double> RowMeans(const std::vector<double>& field, std::size_t rows, std::size_t cols) {
  std::vector<double> out(rows, 0.0);
  for (std::size_t j = 0; j < rows; ++j) {
    double sum = 0;
    for (std::size_t i = 0; i < cols; ++i) sum += field[j * cols + i];
    out[j] = sum / static_cast<double>(cols);
  }
  return out;
}

// What the weight of the gas and of the solids as the gas feels them would carry alone: the
// integral from the outlet down to each row centre of g (rho_f + eps_g rho_g), rho_f = parcels x
// real particles x m_p / (dx dy depth) (depth d_p for the monolayer), lateral means per row.
std::vector<double> WeightProfile(const solver::CaseParams& p, const solver::Grid& g,
                                  const std::vector<double>& mean_eps_s,
                                  const std::vector<double>& parcels) {
  const auto rows = static_cast<std::size_t>(g.ny), cols = static_cast<std::size_t>(g.nx);
  const double depth = p.depth_model == solver::DepthModel::kSlab ? p.depth_m : p.d_p;
  const double mp = p.rho_s * std::numbers::pi / 6.0 * p.d_p * p.d_p * p.d_p;
  const double per_parcel = p.real_per_parcel * mp / (g.dx() * g.dy() * depth);
  std::vector<double> load(rows, 0.0), p_weight(rows, 0.0);
  for (std::size_t j = 0; j < rows; ++j) {
    double sum = 0;
    for (std::size_t i = 0; i < cols; ++i) {
      const std::size_t c = j * cols + i;
      sum += per_parcel * parcels[c] + (1.0 - mean_eps_s[c]) * p.rho_g;
    }
    load[j] = p.gravity * sum / static_cast<double>(cols);
  }
  double acc = 0.5 * g.dy() * (rows > 0 ? load[rows - 1] : 0.0);  // top centre to the outlet
  for (std::size_t j = rows; j-- > 0;) {
    p_weight[j] = acc;
    if (j > 0) acc += 0.5 * g.dy() * (load[j] + load[j - 1]);
  }
  return p_weight;
}

// The mass in the domain from the deposited solids fraction field, a check on the deposition.
// Slab reading: eps_s is linear in the particles of a cell, so the field holds
// sum_c rho_s eps_s dx dy depth. Monolayer reading (Eq. 28-29): each cell's eps_s is inverted to
// its disk area fraction a = (eps_s / 0.8574)^(2/3), i.e. a dx dy / (pi d^2 / 4) particles of
// mass m_p. A cell held at the packing bound (eps_bound_hits) reports less than it holds.
double MassFromEpsS(const solver::CaseParams& p, const solver::RiserSimulation& sim) {
  const auto& cells = sim.fields().grid;
  const double cell_area = cells.dx() * cells.dy();
  double mass = 0;
  for (const double eg : sim.fields().eps_g) {
    const double eps_s = 1.0 - eg;
    if (p.depth_model == solver::DepthModel::kSlab) {
      mass += eps_s * cell_area * p.depth_m * p.rho_s;
    } else if (eps_s > 0) {
      const double a = std::cbrt(std::pow(eps_s / solver::kMonolayerTo3D, 2.0));
      mass += a * cell_area / (0.25 * std::numbers::pi * p.d_p * p.d_p) *
              sim.push().parcel_mass_kg() / p.real_per_parcel;
    }
  }
  return mass;
}

}  // namespace

ProbeAnalysis AnalyzeProbe(const solver::CaseParams& p, const solver::ProbeSignal& pr) {
  ProbeAnalysis r;
  const analysis::SampleStats parcels = analysis::Summarize(pr.parcels);
  const double mean_parcels = parcels.mean;
  const double floor_parcels = Mean(pr.parcels_poisson_var);
  const double var_parcels = parcels.stddev * parcels.stddev;
  const double dispersion = floor_parcels > 0 ? var_parcels / floor_parcels : 0.0;
  r.mean_parcels = mean_parcels;
  r.poisson_variance_parcels = floor_parcels;
  r.effective_parcels = floor_parcels > 0 ? mean_parcels * mean_parcels / floor_parcels : 0.0;
  r.poisson_variance_eps_s = solver::CountingVarianceOfEpsS(
      mean_parcels, floor_parcels, p.real_per_parcel, pr.geometry.area_m2, p.d_p, p.depth_model,
      p.depth_m, p.eps_s_max);
  r.variance_parcels = var_parcels;
  r.variance_eps_s = Variance(pr.eps_s);
  r.dispersion_index = dispersion;
  if (pr.eps_s.size() < 2) return r;  // nothing to analyse in a record this short

  analysis::SignalAnalysisOptions o;
  const auto wavelet = analysis::WaveletByName(o.mra.wavelet);
  o.mra.levels = std::min(7, analysis::DwtMaxLevel(pr.eps_s.size(), wavelet->length()));
  // A window that never saw a parcel has no counting floor; its signal is all zeros, which the
  // temporal test already calls noise.
  if (floor_parcels > 0) o.dispersion_index = dispersion;
  r.signal = analysis::AnalyzeSignal(pr.eps_s, p.sample_rate_hz, o);
  return r;
}

RiserAnalysis AnalyzeRiser(const solver::CaseParams& p, const solver::RiserSimulation& sim,
                           const solver::RiserSampler& s) {
  const solver::Grid& g = sim.fields().grid;
  const auto rows = static_cast<std::size_t>(g.ny), cols = static_cast<std::size_t>(g.nx);
  RiserAnalysis r;
  r.p_axial = RowMeans(s.MeanGasPressure(), rows, cols);
  r.p_axial_weight = WeightProfile(p, g, s.MeanEpsS(), s.MeanParcels());
  r.mass_in_domain_from_eps_s_kg = MassFromEpsS(p, sim);
  const double area = p.width_m * (p.depth_model == solver::DepthModel::kSlab ? p.depth_m : p.d_p);
  const auto& c = sim.push().counters();
  r.gs_out_kg_m2_s = sim.time_s() > 0 ? c.mass_out_top_kg / (sim.time_s() * area) : 0.0;
  for (const auto& pr : s.probes()) r.probes.push_back(AnalyzeProbe(p, pr));
  return r;
}

}  // namespace riser::worker
