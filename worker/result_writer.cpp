#include "worker/result_writer.h"

#include <utility>

namespace riser::worker {

using store::H5Writer;

const char* BuildIsa() { return RISER_BUILD_ISA; }

void WriteIdentity(H5Writer& w, const RunIdentity& id) {
  w.SetAttribute("/", "case_textproto", id.case_textproto);
  w.SetAttribute("/", "case_sha256", id.case_sha256);
  w.SetAttributeUint64("/", "seed", id.seed);
  w.SetAttribute("/", "solver_version", std::string(kSolverVersion));
  w.SetAttribute("/", "build_isa", std::string(BuildIsa()));  // -march of the build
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

std::vector<double> Band(const analysis::FrequencyBand& b) { return {b.low_hz, b.high_hz}; }

// /probes/NAME: the signal, its window and averaging, and the counting noise its parcels imply.
void WriteProbeRecord(H5Writer& w, const solver::CaseParams& p, const solver::ProbeSignal& pr,
                      const ProbeAnalysis& a) {
  const std::string base = "/probes/" + pr.name;
  w.WriteVector(base + "/eps_s", pr.eps_s);
  w.WriteVector(base + "/vp_x", pr.vp_x);
  w.WriteVector(base + "/vp_y", pr.vp_y);
  w.WriteVector(base + "/parcels", pr.parcels);
  w.WriteVector(base + "/parcels_poisson_var", pr.parcels_poisson_var);
  w.SetAttribute(base + "/eps_s", "x", pr.x_m);
  w.SetAttribute(base + "/eps_s", "y", pr.y_m);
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
  w.SetAttribute(base, "mean_parcels", a.mean_parcels);
  w.SetAttribute(base, "poisson_variance_parcels", a.poisson_variance_parcels);
  w.SetAttribute(base, "effective_parcels", a.effective_parcels);
  w.SetAttribute(base, "poisson_variance_eps_s", a.poisson_variance_eps_s);
  w.SetAttribute(base, "variance_parcels", a.variance_parcels);
  w.SetAttribute(base, "variance_eps_s", a.variance_eps_s);
  w.SetAttribute(base, "dispersion_index", a.dispersion_index);
  // Eq. (32) from the velocity histograms of the window's parcels over the record (the paper's
  // reading), beside the per-cell instantaneous /granular.
  const solver::PointTemperature t = solver::PointGranularTemperature(pr.record);
  w.SetAttribute(base, "theta_eq32_m2_s2", t.theta);
  w.SetAttribute(base, "sigma_vx_m_s", t.sigma_u);
  w.SetAttribute(base, "sigma_vy_m_s", t.sigma_v);
  w.SetAttribute(base, "mean_vx_m_s", t.mean_u);
  w.SetAttribute(base, "mean_vy_m_s", t.mean_v);
  w.SetAttribute(base, "velocity_weight", pr.record.w);
}

// /clusters/NAME, with the noise null model beside every statistic.
void WriteClusters(H5Writer& w, const std::string& name, const analysis::SignalAnalysis& a,
                   double dispersion, double time_origin_s) {
  const auto& cl = a.clusters;
  const std::string c = "/clusters/" + name;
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
  w.SetAttributeUint64(c, "null_seed", nl.seed);
  w.SetAttribute(c, "dispersion_index", dispersion);
}

// /spectra/NAME: the Welch PSD and the whole-record periodogram with their peak tests.
void WriteSpectra(H5Writer& w, const std::string& name, const analysis::SignalAnalysis& a) {
  const std::string sg = "/spectra/" + name;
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
}

// /wavelet/NAME: the multiresolution analysis and its band tests (none without an MRA).
void WriteWavelet(H5Writer& w, const std::string& name, const analysis::SignalAnalysis& a) {
  if (!a.mra) return;
  const auto& mra = *a.mra;
  const std::string wg = "/wavelet/" + name;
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

}  // namespace

void WriteProbe(H5Writer& w, const solver::CaseParams& p, const solver::ProbeSignal& pr,
                const ProbeAnalysis& a, double time_origin_s) {
  WriteProbeRecord(w, p, pr, a);
  if (!a.signal) return;
  WriteClusters(w, pr.name, *a.signal, a.dispersion_index, time_origin_s);
  WriteSpectra(w, pr.name, *a.signal);
  WriteWavelet(w, pr.name, *a.signal);
}

namespace {

using Shape = std::pair<std::size_t, std::size_t>;  // rows (ny), columns (nx)

// /mean: the time-averaged fields, the axial pressure profiles and the momentum balance's terms.
void WriteMeans(H5Writer& w, const solver::RiserSampler& s, const RiserAnalysis& a, Shape shape) {
  const auto [rows, cols] = shape;
  w.WriteMatrix("/mean/eps_s", rows, cols, s.MeanEpsS());
  w.WriteMatrix("/mean/vp_x", rows, cols, s.MeanParcelVelocityX());
  w.WriteMatrix("/mean/vp_y", rows, cols, s.MeanParcelVelocityY());
  w.WriteMatrix("/mean/ug_x", rows, cols, s.MeanGasVelocityX());
  w.WriteMatrix("/mean/ug_y", rows, cols, s.MeanGasVelocityY());
  w.WriteMatrix("/mean/parcels", rows, cols, s.MeanParcels());
  // The gas pressure relative to the outlet, and its lateral average per row: the axial profile
  // that a riser's pressure taps measure.
  w.WriteMatrix("/mean/p", rows, cols, s.MeanGasPressure());
  w.WriteVector("/mean/p_axial", a.p_axial);
  w.SetAttribute("/mean/p", "units", std::string("Pa, relative to gas.outlet_pressure_pa"));
  w.SetAttribute("/mean/p_axial", "units",
                 std::string("Pa, relative to gas.outlet_pressure_pa; lateral mean per row of "
                             "/grid/y"));
  w.WriteVector("/mean/p_axial_weight", a.p_axial_weight);
  w.SetAttribute("/mean/p_axial_weight", "units",
                 std::string("Pa: the weight per unit area of the gas and of the solids as the "
                             "gas feels them, from each row centre of /grid/y up to the outlet"));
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
}

// /granular, /collisions (binned by eps_s), /histograms and /tracks.
void WriteStatistics(H5Writer& w, const solver::RiserSampler& s) {
  w.WriteVector("/granular/eps_s_bin", s.granular_temperature().Centres());
  w.WriteVector("/granular/eps_s_edges", s.granular_temperature().edges);
  w.WriteVector("/granular/theta", s.granular_temperature().Means());
  w.WriteVector("/granular/count", s.granular_temperature().count);
  w.WriteVector("/collisions/eps_s_bin", s.collision_frequency().Centres());
  w.WriteVector("/collisions/frequency", s.collision_frequency().Means());
  w.WriteVector("/collisions/frequency_g0_1", s.collision_frequency_g0_one().Means());
  w.WriteVector("/collisions/ktgf", s.collision_frequency_ktgf().Means());
  w.WriteVector("/collisions/count", s.collision_frequency().count);
  // The same, binned on the DSMC's own eps_s of each cell (its parcel count), with the granular
  // temperature binned alike: Figs. 12 and 13 on the eps_s Eq. (2)-(3) were evaluated with.
  const std::string d = "/collisions_dsmc_eps";
  w.WriteVector(d + "/eps_s_bin", s.collision_frequency_dsmc_eps().Centres());
  w.WriteVector(d + "/eps_s_edges", s.collision_frequency_dsmc_eps().edges);
  w.WriteVector(d + "/frequency", s.collision_frequency_dsmc_eps().Means());
  w.WriteVector(d + "/frequency_g0_1", s.collision_frequency_g0_one_dsmc_eps().Means());
  w.WriteVector(d + "/ktgf", s.collision_frequency_ktgf_dsmc_eps().Means());
  w.WriteVector(d + "/theta", s.granular_temperature_dsmc_eps().Means());
  w.WriteVector(d + "/count", s.collision_frequency_dsmc_eps().count);
  w.SetAttribute("/probes", "velocity_moments_since_s", s.point_moments_since_s());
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
}

// /snapshots/K; returns the groups written.
std::vector<std::string> WriteSnapshots(H5Writer& w, const solver::RiserSampler& s, Shape shape) {
  const auto [rows, cols] = shape;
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
  return groups;
}

// /mass_balance, /timings and the DSMC totals on /collisions.
void WriteBalances(H5Writer& w, const solver::RiserSimulation& sim, const RiserAnalysis& a) {
  const auto& c = sim.push().counters();
  w.CreateGroup("/mass_balance");
  w.SetAttribute("/mass_balance", "mass_in_kg", c.mass_in_kg);
  w.SetAttribute("/mass_balance", "mass_out_top_kg", c.mass_out_top_kg);
  w.SetAttribute("/mass_balance", "mass_out_bottom_kg", c.mass_out_bottom_kg);
  w.SetAttribute("/mass_balance", "mass_in_domain_kg",
                 static_cast<double>(sim.parcels().size()) * sim.push().parcel_mass_kg());
  w.SetAttribute("/mass_balance", "mass_in_domain_from_eps_s_kg", a.mass_in_domain_from_eps_s_kg);
  w.SetAttribute("/mass_balance", "gs_out_kg_m2_s", a.gs_out_kg_m2_s);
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
}

}  // namespace

std::vector<std::string> WriteRiser(H5Writer& w, const solver::CaseParams& p,
                                    const solver::RiserSimulation& sim,
                                    const solver::RiserSampler& s, const RiserAnalysis& a) {
  const solver::Grid& g = sim.fields().grid;
  const Shape shape{static_cast<std::size_t>(g.ny), static_cast<std::size_t>(g.nx)};
  WriteGrid(w, g);
  WriteMeans(w, s, a, shape);
  w.WriteVector("/probes/time", s.sample_times());
  const double time_origin_s = s.sample_times().empty() ? 0.0 : s.sample_times().front();
  for (std::size_t k = 0; k < s.probes().size(); ++k) {
    WriteProbe(w, p, s.probes()[k], a.probes[k], time_origin_s);
  }
  WriteStatistics(w, s);
  std::vector<std::string> groups = WriteSnapshots(w, s, shape);
  WriteBalances(w, sim, a);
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
