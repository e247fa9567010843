#include "worker/result_writer.h"

#include <cmath>
#include <numbers>

#include "analysis/signal_analysis.h"
#include "analysis/statistics.h"
#include "solver/porosity.h"

namespace riser::worker {

using store::H5Writer;

void WriteIdentity(H5Writer& w, const RunIdentity& id) {
  w.SetAttribute("/", "case_textproto", id.case_textproto);
  w.SetAttribute("/", "case_sha256", id.case_sha256);
  w.SetAttribute("/", "seed", static_cast<std::int64_t>(id.seed));
  w.SetAttribute("/", "solver_version", std::string(kSolverVersion));
  w.SetAttribute("/", "build_isa", std::string(RISER_BUILD_ISA));  // -march of the build
  w.SetAttribute("/", "wall_time_s", id.wall_time_s);
  w.SetAttribute("/", "steps", static_cast<std::int64_t>(id.steps));
}

void WriteGrid(H5Writer& w, const solver::Grid& g) {
  std::vector<double> x(g.nx), y(g.ny);
  for (int i = 0; i < g.nx; ++i) x[i] = g.xc(i);
  for (int j = 0; j < g.ny; ++j) y[j] = g.yc(j);
  w.WriteVector("/grid/x", x);
  w.WriteVector("/grid/y", y);
}

namespace {

const char* WindowName(solver::ProbeWindow w) {
  switch (w) {
    case solver::ProbeWindow::kCell:
      return "cell";
    case solver::ProbeWindow::kRectangle:
      return "rectangle";
    case solver::ProbeWindow::kDisc:
      return "disc";
  }
  return "cell";
}

double Variance(const std::vector<double>& v) {
  const auto s = analysis::Summarize(v);
  return s.stddev * s.stddev;
}

double Mean(const std::vector<double>& v) { return analysis::Summarize(v).mean; }

std::vector<double> Band(const analysis::FrequencyBand& b) { return {b.low_hz, b.high_hz}; }

}  // namespace

void WriteProbe(H5Writer& w, const solver::CaseParams& p, const solver::ProbeSignal& pr,
                double time_origin_s) {
  const std::string base = "/probes/" + pr.name;
  w.WriteVector(base + "/eps_s", pr.eps_s);
  w.WriteVector(base + "/vp_x", pr.vp_x);
  w.WriteVector(base + "/vp_y", pr.vp_y);
  w.WriteVector(base + "/parcels", pr.parcels);
  w.WriteVector(base + "/parcels_poisson_var", pr.parcels_poisson_var);
  w.SetAttribute(base + "/eps_s", "x", pr.x_m);
  w.SetAttribute(base + "/eps_s", "y", pr.y_m);
  // The instrument: its window, its averaging, and the counting noise its parcels imply.
  const auto& g = pr.geometry;
  w.SetAttribute(base, "x_m", pr.x_m);
  w.SetAttribute(base, "y_m", pr.y_m);
  w.SetAttribute(base, "window", std::string(WindowName(pr.window)));
  w.SetAttribute(base, "window_x0_m", g.x0_m);
  w.SetAttribute(base, "window_x1_m", g.x1_m);
  w.SetAttribute(base, "window_y0_m", g.y0_m);
  w.SetAttribute(base, "window_y1_m", g.y1_m);
  w.SetAttribute(base, "radius_m", g.radius_m);
  w.SetAttribute(base, "window_area_m2", g.area_m2);
  const bool boxcar = pr.averaging == solver::ProbeAveraging::kSampleInterval;
  w.SetAttribute(base, "averaging", std::string(boxcar ? "SAMPLE_INTERVAL" : "INSTANTANEOUS"));
  w.SetAttribute(base, "averaging_s", boxcar ? 1.0 / p.sample_rate_hz : 0.0);
  const analysis::SampleStats parcels = analysis::Summarize(pr.parcels);
  const double mean_parcels = parcels.mean;
  const double floor_parcels = Mean(pr.parcels_poisson_var);
  const double var_parcels = parcels.stddev * parcels.stddev;
  const double dispersion = floor_parcels > 0 ? var_parcels / floor_parcels : 0.0;
  w.SetAttribute(base, "mean_parcels", mean_parcels);
  w.SetAttribute(base, "poisson_variance_parcels", floor_parcels);
  w.SetAttribute(base, "effective_parcels",
                 floor_parcels > 0 ? mean_parcels * mean_parcels / floor_parcels : 0.0);
  w.SetAttribute(
      base, "poisson_variance_eps_s",
      solver::CountingVarianceOfEpsS(mean_parcels, floor_parcels, p.real_per_parcel, g.area_m2,
                                     p.d_p, p.depth_model, p.depth_m, p.eps_s_max));
  w.SetAttribute(base, "variance_parcels", var_parcels);
  w.SetAttribute(base, "variance_eps_s", Variance(pr.eps_s));
  w.SetAttribute(base, "dispersion_index", dispersion);
  if (pr.eps_s.size() < 2) return;  // nothing to analyse in a record this short

  const double rate = p.sample_rate_hz;
  analysis::SignalAnalysisOptions o;
  const auto wavelet = analysis::WaveletByName(o.mra.wavelet);
  o.mra.levels = std::min(7, analysis::DwtMaxLevel(pr.eps_s.size(), wavelet->length()));
  // A window that never saw a parcel has no counting floor; its signal is all zeros, which the
  // temporal test already calls noise.
  if (floor_parcels > 0) o.dispersion_index = dispersion;
  const analysis::SignalAnalysis a = analysis::AnalyzeSignal(pr.eps_s, rate, o);

  const auto& cl = a.clusters;
  const std::string c = "/clusters/" + pr.name;
  w.CreateGroup(c);
  w.SetAttribute(c, "count", static_cast<std::int64_t>(cl.count));
  w.SetAttribute(c, "time_fraction", cl.time_fraction);
  w.SetAttribute(c, "frequency_hz", cl.frequency_hz);
  w.SetAttribute(c, "mean_duration_s", cl.mean_duration_s);
  w.SetAttribute(c, "mean_eps_s_in_cluster", cl.mean_eps_s_in_cluster);
  w.SetAttribute(c, "threshold", cl.threshold);
  w.SetAttribute(c, "sigma_multiplier", cl.sigma_multiplier);
  w.SetAttribute(c, "observation_s", cl.observation_s);
  // start_s and end_s count from the probe record's first sample, at this absolute time.
  w.SetAttribute(c, "time_origin_s", time_origin_s);
  std::vector<double> starts, ends;
  for (const auto& k : cl.clusters) {
    starts.push_back(k.start_s);
    ends.push_back(k.end_s);
  }
  w.WriteVector(c + "/start_s", starts);
  w.WriteVector(c + "/end_s", ends);
  // The noise null model beside every statistic (analysis/signal_analysis.h).
  const auto& nl = a.null;
  const auto& v = a.verdict;
  w.SetAttribute(c, "noise_dominated", static_cast<std::int64_t>(v.noise_dominated ? 1 : 0));
  w.SetAttribute(c, "noise_reason", v.reason);
  w.SetAttribute(c, "null_time_fraction", nl.time_fraction.mean);
  w.SetAttribute(c, "null_time_fraction_sd", nl.time_fraction.sd);
  w.SetAttribute(c, "null_frequency_hz", nl.frequency_hz.mean);
  w.SetAttribute(c, "null_frequency_sd_hz", nl.frequency_hz.sd);
  w.SetAttribute(c, "null_mean_duration_s", nl.mean_duration_s.mean);
  w.SetAttribute(c, "null_mean_duration_sd_s", nl.mean_duration_s.sd);
  w.SetAttribute(c, "frequency_z", nl.frequency_z);
  w.SetAttribute(c, "null_permutations", static_cast<std::int64_t>(nl.permutations));
  w.SetAttribute(c, "null_seed", static_cast<std::int64_t>(nl.seed));
  w.SetAttribute(c, "dispersion_index", dispersion);

  const std::string sg = "/spectra/" + pr.name;
  w.WriteVector(sg + "/freq_hz", a.welch.spectrum.freq_hz);
  w.WriteVector(sg + "/psd", a.welch.spectrum.psd);
  w.WriteVector(sg + "/periodogram_freq_hz", a.periodogram.spectrum.freq_hz);
  w.WriteVector(sg + "/periodogram", a.periodogram.spectrum.psd);
  w.SetAttribute(sg, "white_noise_psd", a.welch.white_noise_psd);
  w.SetAttribute(sg, "peak_hz", a.welch.peak_hz);
  w.SetAttribute(sg, "peak_p", a.welch.p_value);
  w.SetAttribute(sg, "dominant_significant",
                 static_cast<std::int64_t>(a.welch.significant ? 1 : 0));
  if (a.welch.significant) w.SetAttribute(sg, "dominant_hz", a.welch.peak_hz);
  w.SetAttribute(sg, "periodogram_peak_hz", a.periodogram.peak_hz);
  w.SetAttribute(sg, "periodogram_peak_p", a.periodogram.p_value);
  w.SetAttribute(sg, "periodogram_dominant_significant",
                 static_cast<std::int64_t>(a.periodogram.significant ? 1 : 0));
  if (a.periodogram.significant)
    w.SetAttribute(sg, "periodogram_dominant_hz", a.periodogram.peak_hz);

  if (!a.mra) return;
  const auto& mra = *a.mra;
  const std::string wg = "/wavelet/" + pr.name;
  w.CreateGroup(wg);
  w.SetAttribute(wg, "wavelet", mra.wavelet);
  w.SetAttribute(wg, "levels", static_cast<std::int64_t>(mra.levels));
  w.SetAttribute(wg, "mode", std::string(analysis::WaveletModeName(mra.mode)));
  for (int j = 1; j <= mra.levels; ++j) {
    const std::string d = wg + "/detail_" + std::to_string(j);
    w.WriteVector(d, mra.detail[j - 1]);
    w.SetAttributeVector(d, "band_hz", Band(mra.detail_band[j - 1]));
  }
  const std::string ap = wg + "/approx_" + std::to_string(mra.levels);
  w.WriteVector(ap, mra.approx);
  w.SetAttributeVector(ap, "band_hz", Band(mra.approx_band));
  std::vector<double> var, white, sd, pv, sig;
  for (const auto& t : a.wavelet.levels) {
    var.push_back(t.variance);
    white.push_back(t.white_noise_variance);
    sd.push_back(t.null_sd);
    pv.push_back(t.p_value);
    sig.push_back(t.significant ? 1.0 : 0.0);
  }
  w.WriteVector(wg + "/level_variance", var);
  w.WriteVector(wg + "/white_noise_variance", white);
  w.WriteVector(wg + "/null_sd", sd);
  w.WriteVector(wg + "/level_p", pv);
  w.WriteVector(wg + "/significant", sig);
  w.SetAttribute(wg, "cluster_level", static_cast<std::int64_t>(a.wavelet.cluster_level));
  w.SetAttribute(wg, "has_cluster_band", static_cast<std::int64_t>(a.wavelet.estimate ? 1 : 0));
  if (a.wavelet.estimate) {
    w.SetAttribute(wg, "cluster_frequency_hz", a.wavelet.estimate->frequency_hz);
    w.SetAttributeVector(wg, "cluster_band_hz", Band(a.wavelet.estimate->band));
    w.SetAttributeVector(wg, "significant_band_hz", Band(a.wavelet.significant_band));
  }
}

std::vector<std::string> WriteRiser(H5Writer& w, const solver::CaseParams& p,
                                    const solver::RiserSimulation& sim,
                                    const solver::RiserSampler& s) {
  const solver::Grid& g = sim.fields().grid;
  const auto rows = static_cast<std::size_t>(g.ny), cols = static_cast<std::size_t>(g.nx);
  WriteGrid(w, g);
  const std::vector<double> mean_eps_s = s.MeanEpsS();
  const std::vector<double> parcels = s.MeanParcels();
  w.WriteMatrix("/mean/eps_s", rows, cols, mean_eps_s);
  w.WriteMatrix("/mean/vp_x", rows, cols, s.MeanParcelVelocityX());
  w.WriteMatrix("/mean/vp_y", rows, cols, s.MeanParcelVelocityY());
  w.WriteMatrix("/mean/ug_x", rows, cols, s.MeanGasVelocityX());
  w.WriteMatrix("/mean/ug_y", rows, cols, s.MeanGasVelocityY());
  w.WriteMatrix("/mean/parcels", rows, cols, parcels);
  // The gas pressure relative to the outlet, and its lateral average per row: the axial profile
  // that a riser's pressure taps measure.
  const std::vector<double> p_mean = s.MeanGasPressure();
  w.WriteMatrix("/mean/p", rows, cols, p_mean);
  std::vector<double> p_axial(rows, 0.0);
  for (std::size_t j = 0; j < rows; ++j) {
    double sum = 0;
    for (std::size_t i = 0; i < cols; ++i) sum += p_mean[j * cols + i];
    p_axial[j] = sum / static_cast<double>(cols);
  }
  w.WriteVector("/mean/p_axial", p_axial);
  w.SetAttribute("/mean/p", "units", std::string("Pa, relative to gas.outlet_pressure_pa"));
  w.SetAttribute("/mean/p_axial", "units",
                 std::string("Pa, relative to gas.outlet_pressure_pa; lateral mean per row of "
                             "/grid/y"));
  // What the weight of the gas and of the solids as the gas feels them would carry alone: the
  // integral from the outlet down to each row centre of g (rho_f + eps_g rho_g), rho_f = parcels x
  // real particles x m_p / (dx dy depth) (depth d_p for the monolayer), lateral means per row.
  {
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
    w.WriteVector("/mean/p_axial_weight", p_weight);
    w.SetAttribute("/mean/p_axial_weight", "units",
                   std::string("Pa: the weight per unit area of the gas and of the solids as the "
                               "gas feels them, from each row centre of /grid/y up to the outlet"));
  }
  w.SetAttribute("/mean", "samples", static_cast<std::int64_t>(s.samples()));
  // The terms of the gas's axial momentum balance beside the pressure (docs/riser.md, "Pressure
  // profile and momentum balance"): the drag the gas feels, its wall shear, the pressure taps.
  w.WriteMatrix("/mean/drag_y", rows, cols, s.MeanDragY());
  w.SetAttribute("/mean/drag_y", "units",
                 std::string("N/m^3, axial interphase source S_p-g (the gas feels -S)"));
  w.WriteVector("/mean/wall_shear", s.MeanWallShear());
  w.SetAttribute("/mean/wall_shear", "units",
                 std::string("Pa, gas shear stress of both side walls summed, per row of /grid/y, "
                             "positive against upward gas"));
  w.WriteVector("/mean/solids_wall_force", s.MeanSolidsWallForce());
  w.SetAttribute("/mean/solids_wall_force", "units",
                 std::string("N/m^3, axial force of the particles' wall rebounds per unit volume "
                             "of each row of /grid/y (depth of the depth model), positive when "
                             "the walls slow upward particles"));
  if (s.samples() > 0) {
    w.WriteMatrix("/pressure_taps/p_axial", s.samples(), rows, s.axial_pressure_series());
    w.SetAttribute("/pressure_taps/p_axial", "units",
                   std::string("Pa, relative to gas.outlet_pressure_pa; lateral mean per row of "
                               "/grid/y (columns) at each time of /probes/time (rows)"));
  }

  w.WriteVector("/probes/time", s.sample_times());
  for (const auto& pr : s.probes()) {
    WriteProbe(w, p, pr, s.sample_times().empty() ? 0.0 : s.sample_times().front());
  }

  w.WriteVector("/granular/eps_s_bin", s.granular_temperature().Centres());
  w.WriteVector("/granular/eps_s_edges", s.granular_temperature().edges);
  w.WriteVector("/granular/theta", s.granular_temperature().Means());
  w.WriteVector("/granular/count", s.granular_temperature().count);
  w.WriteVector("/collisions/eps_s_bin", s.collision_frequency().Centres());
  w.WriteVector("/collisions/frequency", s.collision_frequency().Means());
  w.WriteVector("/collisions/frequency_g0_1", s.collision_frequency_g0_one().Means());
  w.WriteVector("/collisions/ktgf", s.collision_frequency_ktgf().Means());
  w.WriteVector("/collisions/count", s.collision_frequency().count);

  for (const auto* h : {&s.lateral_velocity(), &s.axial_velocity()}) {
    const std::string base =
        std::string("/histograms/") + (h == &s.lateral_velocity() ? "vp_x" : "vp_y");
    w.WriteVector(base + "/edges", h->Edges());
    w.WriteVector(base + "/counts", h->counts);
    w.SetAttribute(base, "mean", h->Mean());
    w.SetAttribute(base, "sigma", h->Sigma());
  }

  for (const auto& tr : s.tracks()) {
    const std::string base = "/tracks/" + std::to_string(tr.id);
    w.WriteVector(base + "/t", tr.t);
    w.WriteVector(base + "/x", tr.x);
    w.WriteVector(base + "/y", tr.y);
    w.WriteVector(base + "/vx", tr.vx);
    w.WriteVector(base + "/vy", tr.vy);
  }

  std::vector<std::string> groups;
  for (std::size_t k = 0; k < s.snapshots().size(); ++k) {
    const auto& sn = s.snapshots()[k];
    const std::string base = "/snapshots/" + std::to_string(k);
    w.WriteMatrix(base + "/eps_s", rows, cols, sn.eps_s);
    w.WriteMatrix(base + "/ug_x", rows, cols, sn.ug_x);
    w.WriteMatrix(base + "/ug_y", rows, cols, sn.ug_y);
    w.WriteMatrix(base + "/vp_x", rows, cols, sn.vp_x);
    w.WriteMatrix(base + "/vp_y", rows, cols, sn.vp_y);
    w.SetAttribute(base, "time_s", sn.time_s);
    groups.push_back(base);
  }

  const auto& c = sim.push().counters();
  w.CreateGroup("/mass_balance");
  w.SetAttribute("/mass_balance", "mass_in_kg", c.mass_in_kg);
  w.SetAttribute("/mass_balance", "mass_out_top_kg", c.mass_out_top_kg);
  w.SetAttribute("/mass_balance", "mass_out_bottom_kg", c.mass_out_bottom_kg);
  w.SetAttribute("/mass_balance", "mass_in_domain_kg",
                 static_cast<double>(sim.parcels().size()) * sim.push().parcel_mass_kg());
  {
    // The same mass from the deposited solids fraction field, a check on the deposition. Slab
    // reading: eps_s is linear in the particles of a cell, so the field holds
    // sum_c rho_s eps_s dx dy depth. Monolayer reading (Eq. 28-29): each cell's eps_s is inverted
    // to its disk area fraction a = (eps_s / 0.8574)^(2/3), i.e. a dx dy / (pi d^2 / 4) particles
    // of mass m_p. A cell held at the packing bound (eps_bound_hits) reports less than it holds.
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
    w.SetAttribute("/mass_balance", "mass_in_domain_from_eps_s_kg", mass);
  }
  const double area = p.width_m * (p.depth_model == solver::DepthModel::kSlab ? p.depth_m : p.d_p);
  w.SetAttribute("/mass_balance", "gs_out_kg_m2_s",
                 sim.time_s() > 0 ? c.mass_out_top_kg / (sim.time_s() * area) : 0.0);
  w.SetAttribute("/mass_balance", "eps_bound_hits", static_cast<std::int64_t>(c.eps_bound_hits));
  w.SetAttribute("/mass_balance", "wall_impacts", static_cast<std::int64_t>(c.wall_impacts));

  const auto& t = sim.timings();
  w.CreateGroup("/timings");
  w.SetAttribute("/timings", "gas_s", t.gas_s);
  w.SetAttribute("/timings", "push_s", t.push_s);
  w.SetAttribute("/timings", "sort_s", t.sort_s);
  w.SetAttribute("/timings", "collide_s", t.collide_s);
  w.SetAttribute("/timings", "deposit_s", t.deposit_s);
  if (sim.collisions_on()) {
    const auto& d = sim.dsmc().totals();
    w.CreateGroup("/collisions");
    w.SetAttribute("/collisions", "events", static_cast<std::int64_t>(d.collision_events));
    w.SetAttribute("/collisions", "subcycled_cell_steps",
                   static_cast<std::int64_t>(d.subcycled_cell_steps));
    w.SetAttribute("/collisions", "max_guard_probability", d.max_guard_probability);
  }
  return groups;
}

void WriteBox(H5Writer& w, const std::vector<solver::BoxCoolingSample>& samples) {
  std::vector<double> t, theta, theta_rot, coll, events;
  for (const auto& s : samples) {
    t.push_back(s.time_s);
    theta.push_back(s.theta);
    theta_rot.push_back(s.theta_rot);
    coll.push_back(static_cast<double>(s.parcel_collisions));
    events.push_back(static_cast<double>(s.collision_events));
  }
  w.WriteVector("/box/time", t);
  w.WriteVector("/box/theta", theta);
  w.WriteVector("/box/theta_rot", theta_rot);
  w.WriteVector("/box/collisions", coll);
  w.WriteVector("/box/collision_events", events);
  if (!samples.empty()) {
    w.SetAttribute("/box", "subcycled_cell_steps",
                   static_cast<std::int64_t>(samples.back().subcycled_cell_steps));
    w.SetAttribute("/box", "max_guard_probability", samples.back().max_guard_probability);
  }
}

void WriteSingleParcel(H5Writer& w, const std::vector<solver::TrackPoint>& track) {
  std::vector<double> t, x, y, vx, vy, om;
  for (const auto& p : track) {
    t.push_back(p.t_s);
    x.push_back(p.x_m);
    y.push_back(p.y_m);
    vx.push_back(p.u);
    vy.push_back(p.v);
    om.push_back(p.omega);
  }
  w.WriteVector("/tracks/0/t", t);
  w.WriteVector("/tracks/0/x", x);
  w.WriteVector("/tracks/0/y", y);
  w.WriteVector("/tracks/0/vx", vx);
  w.WriteVector("/tracks/0/vy", vy);
  w.WriteVector("/tracks/0/omega", om);
}

void WriteGasChannel(H5Writer& w, const solver::GasChannelResult& r) {
  w.WriteVector("/channel/x", r.x_m);
  w.WriteVector("/channel/v_outlet", r.v_outlet);
  w.WriteVector("/channel/y", r.y_m);
  w.WriteVector("/channel/p_mean", r.p_mean);
  w.SetAttribute("/channel", "steady", static_cast<std::int64_t>(r.steady ? 1 : 0));
  w.SetAttribute("/channel", "max_divergence_linf", r.max_divergence_linf);
  std::vector<double> t, residual, in, out;
  for (const auto& h : r.history) {
    t.push_back(h.time_s);
    residual.push_back(h.residual);
    in.push_back(h.inflow_kg_s_m);
    out.push_back(h.outflow_kg_s_m);
  }
  w.WriteVector("/channel/history/time", t);
  w.WriteVector("/channel/history/residual", residual);
  w.WriteVector("/channel/history/inflow_kg_s_m", in);
  w.WriteVector("/channel/history/outflow_kg_s_m", out);
}

}  // namespace riser::worker
