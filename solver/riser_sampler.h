// What a riser run measures (Sec. 4 of the seed paper), sampled at the case's rate after the
// averaging start: probe signals of eps_s and particle velocity (Figs. 6-7, 9), running means of
// eps_s and of particle and gas velocities (Figs. 8, 10), particle velocity histograms (Fig. 11),
// granular temperature (Eq. 32) and collision frequency (with g0, with g0 = 1, Eq. 33) binned by
// eps_s (Figs. 12-13), tracked parcel trajectories (Fig. 5), and field snapshots (Fig. 4).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "solver/case_params.h"
#include "solver/collision_dsmc.h"
#include "solver/fields.h"
#include "solver/interpolation.h"
#include "solver/parcels.h"
#include "solver/state_archive.h"

namespace riser::solver {

// One probe's measuring window on the grid (docs/analysis.md, "Probes"): which cells it covers and
// by how much.
struct ProbeWindowGeometry {
  double x0_m = 0, x1_m = 0, y0_m = 0, y1_m = 0;  // bounding box [m]
  double radius_m = 0;                            // kDisc only
  double area_m2 = 0;                             // sum over cells of overlap x cell area
  // Cell-centred nodes with a non-zero overlap and their overlap fractions o_c = |window ∩ cell|
  // / |cell|, in node order.
  std::vector<std::size_t> nodes;
  std::vector<double> overlap;
  // Cells whose parcels can deposit into those nodes (the nodes' cells and one ring around
  // them), inclusive.
  int ci0 = 0, ci1 = 0, cj0 = 0, cj1 = 0;
  // The overlap of every node that the stencil of a parcel in that search box reaches (the box and
  // a ring of zeros around it), row-major from (ci0 - 1, cj0 - 1).
  std::vector<double> padded_overlap;
};

// The window of probe p on the grid (cell, rectangle or disc; docs/analysis.md). Parts of the
// window outside the grid are dropped (the validator keeps windows inside the domain).
ProbeWindowGeometry WindowOnGrid(const Probe& p, const Grid& grid);

struct ProbeSignal {
  std::string name;
  double x_m = 0, y_m = 0;
  ProbeWindow window = ProbeWindow::kCell;
  ProbeAveraging averaging = ProbeAveraging::kSampleInterval;
  ProbeWindowGeometry geometry;
  // Per sample:
  std::vector<double> eps_s;       // the window's solids fraction [-] (Eq. 28-29 or slab)
  std::vector<double> vp_x, vp_y;  // the window's parcel velocity, weighted as eps_s (0 if none)
  std::vector<double> parcels;     // parcels in the window (deposit-weighted, averaged as eps_s)
  // sum over parcels of (time-averaged window weight)^2 [parcels^2]: for independent parcels the
  // variance of that sample's parcel count (Campbell's theorem; Poisson counting noise).
  std::vector<double> parcels_poisson_var;
  // The velocity moments of the window's parcels over the whole record, every step of every
  // sample weighted as eps_s (the step's box-car weight x the parcel's window real particles):
  // the velocity histogram at this point over time, from which the paper takes Eq. (32)
  // (PointGranularTemperature).
  struct VelocityMoments {
    double w = 0;             // sum of weights [s x real particles]
    double su = 0, sv = 0;    // sum of weight x u (v)
    double suu = 0, svv = 0;  // sum of weight x u^2 (v^2)
  } record;
};

// Eq. (32) as the paper evaluates it: theta = sigma_y^2 / 3 + 2 sigma_x^2 / 3 with the standard
// deviations of the velocity histograms of the particles at one point over time (its Fig. 11), so
// the time-mean velocity at the point is removed but its fluctuation in time (clusters passing)
// is not. The per-cell granular_temperature() removes each cell's instantaneous mean instead.
// Zero weight: everything 0.
struct PointTemperature {
  double mean_u = 0, mean_v = 0;    // time-mean parcel velocity in the window [m/s]
  double sigma_u = 0, sigma_v = 0;  // standard deviations of the histograms [m/s]
  double theta = 0;                 // Eq. (32) [m^2/s^2]
};
PointTemperature PointGranularTemperature(const ProbeSignal::VelocityMoments& m);

// The counting-noise variance of a probe's eps_s implied by its parcels: a Poisson number N of
// parcels with mean n_eff = mean_parcels^2 / poisson_var_parcels, each worth poisson_var_parcels /
// mean_parcels parcels (the same mean and variance of the parcel count), through eps_s(count) of
// the window (slab: linear, and the variance is exact; monolayer: Eq. 29, exact for whole parcels
// in an unweighted window, else matched in the first two moments of the count).
double CountingVarianceOfEpsS(double mean_parcels, double poisson_var_parcels,
                              double real_per_parcel, double window_area_m2, double d_p,
                              DepthModel model, double depth_m, double eps_s_max);

struct Track {
  std::uint64_t id = 0;
  std::vector<double> t, x, y, vx, vy;
};

struct Snapshot {
  double time_s = 0;
  std::vector<double> eps_s, ug_x, ug_y, vp_x, vp_y;  // per cell, row-major ny x nx
};

// Mean of a quantity in bins of eps_s.
struct EpsBinned {
  std::vector<double> edges;  // bin edges of eps_s, size bins + 1
  std::vector<double> sum;    // per bin
  std::vector<double> count;  // per bin: cell-samples that contributed
  void Add(double eps_s, double value);
  std::vector<double> Centres() const;
  std::vector<double> Means() const;  // 0 where a bin is empty (see count)
};

struct Histogram {
  double lo = 0, width = 0;         // first edge and bin width [m/s]
  std::vector<double> counts;       // values below/above the range go to the first/last bin
  double sum = 0, sum2 = 0, n = 0;  // for the mean and the (N-1) standard deviation
  void Add(double v);
  std::vector<double> Edges() const;
  double Mean() const;
  double Sigma() const;
};

class RiserSampler {
 public:
  // From this many parcels on, the probes' window sums of a step run on the OpenMP threads, one
  // probe at a time per thread (below it a parallel region costs more than it shares out, as for
  // CellSort::kParallelSortMinParcels). The sums are the same on any thread count.
  static constexpr std::size_t kParallelProbesMinParcels = 16384;

  RiserSampler(const CaseParams& params, const Grid& grid);

  // Called after each step with the state at time t_s; samples when a sample time has passed.
  // dt_s is the step just taken (the DSMC counters are per step). dsmc is the step's DSMC, whose
  // cell sort holds the parcels' current order (the probes read each window's parcels from it),
  // or nullptr when the step ran no collisions (the probes then scan every parcel).
  void AfterStep(double t_s, double dt_s, const GasFields& fields, const Parcels& parcels,
                 const DsmcCollisions* dsmc);

  const std::vector<double>& sample_times() const { return times_; }
  const std::vector<ProbeSignal>& probes() const { return probes_; }
  const std::vector<Track>& tracks() const { return tracks_; }
  const std::vector<Snapshot>& snapshots() const { return snapshots_; }
  std::size_t samples() const { return times_.size(); }

  // Time means over the samples, per cell (row-major ny x nx). Parcel velocities are weighted by
  // the parcels present (cells never visited read 0; mean_parcels tells which).
  std::vector<double> MeanEpsS() const;
  std::vector<double> MeanParcelVelocityX() const;
  std::vector<double> MeanParcelVelocityY() const;
  std::vector<double> MeanGasVelocityX() const;
  std::vector<double> MeanGasVelocityY() const;
  // Time-mean gas pressure relative to the outlet pressure, p - outlet_pressure_pa [Pa].
  std::vector<double> MeanGasPressure() const;
  // Time-mean axial interphase source S_p-g,y = fields.drag_y: the drag of the gas on the
  // particles per unit volume, which the gas feels as -S [N/m^3].
  std::vector<double> MeanDragY() const;
  // Time-mean gas shear stress on the side walls per row, both walls summed, positive against
  // upward gas: (mu_g + mu_t) 2 v_c / dx at the wall cells (v_c the cell-centre gas velocity; the
  // solver's corner stress with its mirrored ghost v, taken at the cell centre) [Pa].
  std::vector<double> MeanWallShear() const;
  // Takes the push's cumulative wall impulse per row (ParcelPushState::wall_impulse_y) after
  // AfterStep; it is read at the first and at the last sample, so that MeanSolidsWallForce covers
  // the sampled time.
  void RecordWallImpulse(const std::vector<double>& cumulative);
  // Axial force of the particles on the side walls per unit volume of each row, over the sampled
  // time: (impulse at the last sample - at the first) / (time between them) / (W dy depth), with
  // the depth of the depth model (d_p for the monolayer) [N/m^3]; zeros before two samples.
  std::vector<double> MeanSolidsWallForce() const;
  // Lateral-mean gas pressure of every sample, row by row (samples x ny, row-major) [Pa]: the
  // riser's pressure taps as time series.
  const std::vector<double>& axial_pressure_series() const { return p_axial_series_; }
  std::vector<double> MeanParcels() const;

  const Histogram& lateral_velocity() const { return hist_u_; }
  const Histogram& axial_velocity() const { return hist_v_; }
  const EpsBinned& granular_temperature() const { return theta_; }  // Eq. (32) [m^2/s^2]
  const EpsBinned& collision_frequency() const { return fc_; }      // per particle, with g0 [1/s]
  const EpsBinned& collision_frequency_g0_one() const { return fc_g0_one_; }  // g0 = 1 [1/s]
  const EpsBinned& collision_frequency_ktgf() const { return fc_ktgf_; }      // Eq. (33) [1/s]
  // The same four binned on the eps_s the DSMC evaluates Eq. (2)-(3) with: the cell's parcel count
  // x real particles per parcel over its volume (DsmcCellCounters::eps_s), where the ones above
  // are binned on the gas field's eps_s = 1 - eps_g (the deposit of Eq. 27, spread over the
  // neighbouring nodes). Eq. (33) here takes that eps_s and its g0 (Eq. 3). Empty without DSMC.
  const EpsBinned& granular_temperature_dsmc_eps() const { return theta_dsmc_; }
  const EpsBinned& collision_frequency_dsmc_eps() const { return fc_dsmc_; }
  const EpsBinned& collision_frequency_g0_one_dsmc_eps() const { return fc_g0_one_dsmc_; }
  const EpsBinned& collision_frequency_ktgf_dsmc_eps() const { return fc_ktgf_dsmc_; }
  // The time from which the probes' record moments (ProbeSignal::record) accumulate: the
  // averaging start (the first sample), or, after a restart from a checkpoint of layout 1 or 2
  // (which did not keep them), the first sample after the restart.
  double point_moments_since_s() const { return point_moments_since_s_; }

  // Restartable state under the name prefix "sampler/" (everything above, bit for bit), in named
  // entries of layout kStateLayout; Load also reads layouts 1 and 2 (riser_sampler.cpp).
  static constexpr int kStateLayout = 3;
  void Save(StateWriter& w) const;
  void Load(const StateReader& r);

 private:
  void Sample(double t_s, double dt_s, const GasFields& fields, const Parcels& parcels,
              const DsmcCollisions* dsmc);
  void CountParcels(const Parcels& parcels);  // n_, su_, sv_, suu_, svv_ and the histograms
  void SampleRows(const GasFields& fields, const std::vector<double>& ugy);
  void SampleCellTemperature(std::size_t c, double eps_s, double dt_s, const DsmcCollisions* dsmc);
  void ChooseTracks(const Parcels& parcels);
  void RecordTracks(double t_s, const Parcels& parcels);
  void TakeSnapshot(double t_s, const GasFields& fields, const Parcels& parcels);
  std::size_t CellOf(double x, double y) const;
  // Adds this step's window solids of every probe to its accumulator (weight: dt for
  // kSampleInterval; the sampling step alone, weight 1, for kInstantaneous).
  void AccumulateProbes(double dt_s, bool sampling, const Parcels& parcels,
                        const DsmcCollisions* dsmc);
  // Closes every probe's accumulator into one sample.
  void SampleProbes();
  struct WindowSums;  // one probe's window sums of one step (riser_sampler.cpp)
  void VisitSortedRows(WindowSums& sums, const CellSort& sort, std::vector<double>& scratch) const;
  void VisitAllParcels(WindowSums& sums) const;

  // Save and Load's parts under the prefix s.
  void SaveProbes(StateWriter& w, const std::string& s) const;
  void SaveTracks(StateWriter& w, const std::string& s) const;
  void SaveSnapshots(StateWriter& w, const std::string& s) const;
  void LoadProbes(const StateReader& r, const std::string& s, int layout);
  void LoadTracks(const StateReader& r, const std::string& s);
  void LoadSnapshots(const StateReader& r, const std::string& s);

  // A probe's running box-car: sums of weight x (window solids, solids-weighted velocities), and
  // per parcel seen since the last sample its sum of weight x window real particles. The parcels
  // are kept in the order they were first seen (step order, then slot order: the same on any
  // thread count), found again by an open-addressing table on their ids.
  struct ProbeAccumulator {
    double weight = 0;        // sum of dt (or 1 for an instantaneous sample)
    double solids = 0;        // sum of weight x window real particles
    double su = 0, sv = 0;    // sum of weight x window real particles x u (v)
    double suu = 0, svv = 0;  // sum of weight x window real particles x u^2 (v^2)
    // false from a restart of layout 1 or 2 (no suu, svv) until the open sample closes: that
    // sample stays out of ProbeSignal::record.
    bool moments_valid = true;
    std::vector<std::uint64_t> id;
    std::vector<double> share;         // parcel id[k]'s sum of weight x window real particles
    std::vector<std::uint32_t> table;  // k + 1 of the id hashed there; 0 empty; size 2^n
    void Add(std::uint64_t parcel, double value);
    void Clear();
  };

  CaseParams params_;
  Grid grid_;
  double next_sample_ = 0, next_snapshot_ = 0;
  std::vector<double> times_;
  std::vector<ProbeSignal> probes_;
  std::vector<ProbeAccumulator> acc_;
  bool accumulating_ = false;  // the first sample's interval has begun
  Lattice deposit_;            // the solids deposit's lattice (ParcelPush's cell lattice)
  // AccumulateProbes: one row's window weights, one vector per OpenMP thread.
  std::vector<std::vector<double>> scratch_w_;
  std::vector<Track> tracks_;
  bool tracks_chosen_ = false;
  std::vector<Snapshot> snapshots_;
  // Per-cell scratch of the current sample: parcel count and velocity moments.
  std::vector<double> n_, su_, sv_, suu_, svv_;
  // Per-cell sums over samples.
  std::vector<double> sum_eps_, sum_ug_x_, sum_ug_y_, sum_pu_, sum_pv_, sum_n_, sum_p_;
  std::vector<double> sum_drag_y_;      // per cell
  std::vector<double> sum_wall_shear_;  // per row
  std::vector<double> p_axial_series_;  // samples x ny
  // RecordWallImpulse: the cumulative impulse at the first and at the latest sample, and the
  // samples seen when it was last read.
  std::vector<double> wall_impulse_first_, wall_impulse_last_;
  std::size_t wall_impulse_samples_ = 0;
  Histogram hist_u_, hist_v_;
  EpsBinned theta_, fc_, fc_g0_one_, fc_ktgf_;
  EpsBinned theta_dsmc_, fc_dsmc_, fc_g0_one_dsmc_, fc_ktgf_dsmc_;
  double point_moments_since_s_ = 0;
};

// Cell-centred gas velocity from the staggered faces (mean of the two faces of the cell).
void CellCentredGasVelocity(const GasFields& f, std::vector<double>& ux, std::vector<double>& uy);

}  // namespace riser::solver
