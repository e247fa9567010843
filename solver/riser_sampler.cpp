#include "solver/riser_sampler.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>

#ifdef _OPENMP
#include <omp.h>
#endif

#include "solver/parcel_push.h"
#include "solver/porosity.h"
#include "solver/radial_distribution.h"

namespace riser::solver {

void EpsBinned::Add(double eps_s, double value) {
  const auto it = std::upper_bound(edges.begin(), edges.end(), eps_s);
  const std::size_t bins = edges.size() - 1;
  std::size_t k = it == edges.begin() ? 0 : static_cast<std::size_t>(it - edges.begin()) - 1;
  k = std::min(k, bins - 1);
  sum[k] += value;
  count[k] += 1;
}

std::vector<double> EpsBinned::Centres() const {
  std::vector<double> c(edges.size() - 1);
  for (std::size_t k = 0; k + 1 < edges.size(); ++k) c[k] = 0.5 * (edges[k] + edges[k + 1]);
  return c;
}

std::vector<double> EpsBinned::Means() const {
  std::vector<double> m(sum.size(), 0.0);
  for (std::size_t k = 0; k < sum.size(); ++k) m[k] = count[k] > 0 ? sum[k] / count[k] : 0.0;
  return m;
}

void Histogram::Add(double v) {
  const double pos = (v - lo) / width;
  const auto bins = static_cast<long>(counts.size());
  long k = static_cast<long>(std::floor(pos));
  k = std::clamp(k, 0L, bins - 1);
  counts[static_cast<std::size_t>(k)] += 1;
  sum += v;
  sum2 += v * v;
  n += 1;
}

std::vector<double> Histogram::Edges() const {
  std::vector<double> e(counts.size() + 1);
  for (std::size_t k = 0; k < e.size(); ++k) e[k] = lo + width * static_cast<double>(k);
  return e;
}

double Histogram::Mean() const { return n > 0 ? sum / n : 0.0; }

double Histogram::Sigma() const {
  // sigma = sqrt(1/(N-1) sum (v_i - v_m)^2), as the paper defines it under Fig. 11.
  if (n < 2) return 0.0;
  const double var = (sum2 - sum * sum / n) / (n - 1);
  return var > 0 ? std::sqrt(var) : 0.0;
}

void CellCentredGasVelocity(const GasFields& f, std::vector<double>& ux, std::vector<double>& uy) {
  const Grid& g = f.grid;
  ux.assign(g.cells(), 0.0);
  uy.assign(g.cells(), 0.0);
  for (int j = 0; j < g.ny; ++j) {
    for (int i = 0; i < g.nx; ++i) {
      const std::size_t c = g.cell(i, j);
      ux[c] = 0.5 * (f.u[f.u_index(i, j)] + f.u[f.u_index(i + 1, j)]);
      uy[c] = 0.5 * (f.v[f.v_index(i, j)] + f.v[f.v_index(i, j + 1)]);
    }
  }
}

namespace {

// Bins of eps_s for Figs. 12-13: fine where the riser spends its time, coarse near packing.
std::vector<double> EpsEdges(double eps_max) {
  std::vector<double> e = {0,    0.001, 0.002, 0.003, 0.005, 0.0075, 0.01, 0.015, 0.02, 0.03, 0.04,
                           0.05, 0.06,  0.08,  0.1,   0.12,  0.15,   0.2,  0.25,  0.3,  0.4,  0.5};
  e.push_back(eps_max);
  return e;
}

EpsBinned MakeBins(double eps_max) {
  EpsBinned b;
  b.edges = EpsEdges(eps_max);
  b.sum.assign(b.edges.size() - 1, 0.0);
  b.count.assign(b.edges.size() - 1, 0.0);
  return b;
}

Histogram MakeHistogram(double lo, double hi, double width) {
  Histogram h;
  h.lo = lo;
  h.width = width;
  h.counts.assign(static_cast<std::size_t>(std::lround((hi - lo) / width)), 0.0);
  return h;
}

}  // namespace

namespace {

// Length of [a0, a1] ∩ [b0, b1].
double Overlap1D(double a0, double a1, double b0, double b1) {
  return std::max(0.0, std::min(a1, b1) - std::max(a0, b0));
}

// Area of the disc (cx, cy, r) inside the rectangle [x0, x1] x [y0, y1]: the chord of each of
// kStrips vertical strips (midpoint rule in x), clamped to [y0, y1]. The integrand is smooth but
// for the square-root ends of the chord; 256 strips per cell put the relative error of a cell's
// share below 1e-5, and the window's area is taken as the sum of the shares, so a uniform field
// reads its exact mean whatever the error.
double DiscInRectangle(double cx, double cy, double r, double x0, double x1, double y0, double y1) {
  constexpr int kStrips = 256;
  const double a = std::max(x0, cx - r), b = std::min(x1, cx + r);
  if (!(b > a)) return 0.0;
  const double h = (b - a) / kStrips;
  double area = 0;
  for (int k = 0; k < kStrips; ++k) {
    const double x = a + (k + 0.5) * h;
    const double half = std::sqrt(std::max(0.0, r * r - (x - cx) * (x - cx)));
    area += Overlap1D(cy - half, cy + half, y0, y1);
  }
  return area * h;
}

}  // namespace

namespace {

// The window's bounding box (and radius for a disc).
ProbeWindowGeometry WindowBounds(const Probe& p, const Grid& grid) {
  ProbeWindowGeometry g;
  const double dx = grid.dx(), dy = grid.dy();
  switch (p.window) {
    case ProbeWindow::kCell: {
      const int i = std::clamp(static_cast<int>(std::floor(p.x_m / dx)), 0, grid.nx - 1);
      const int j = std::clamp(static_cast<int>(std::floor(p.y_m / dy)), 0, grid.ny - 1);
      g.x0_m = i * dx;
      g.x1_m = (i + 1) * dx;
      g.y0_m = j * dy;
      g.y1_m = (j + 1) * dy;
      break;
    }
    case ProbeWindow::kRectangle:
      g.x0_m = p.x_m - 0.5 * p.width_m;
      g.x1_m = p.x_m + 0.5 * p.width_m;
      g.y0_m = p.y_m - 0.5 * p.height_m;
      g.y1_m = p.y_m + 0.5 * p.height_m;
      break;
    case ProbeWindow::kDisc:
      g.radius_m = p.radius_m;
      g.x0_m = p.x_m - p.radius_m;
      g.x1_m = p.x_m + p.radius_m;
      g.y0_m = p.y_m - p.radius_m;
      g.y1_m = p.y_m + p.radius_m;
      break;
  }
  return g;
}

// The search box of the parcels that deposit into the nodes of cells [i0, i1] x [j0, j1], and the
// padded overlap array over it.
void SetDepositSearchBox(ProbeWindowGeometry& g, const Grid& grid, int i0, int i1, int j0, int j1) {
  // A parcel deposits into the four cell-centred nodes around it (Eq. 27 reversed), so the
  // window's nodes receive from parcels in their cells and the ring around them; periodic grids
  // wrap (the box scene has no probes, but the search stays correct).
  g.ci0 = std::max(0, i0 - 1);
  g.ci1 = std::min(grid.nx - 1, i1 + 1);
  g.cj0 = std::max(0, j0 - 1);
  g.cj1 = std::min(grid.ny - 1, j1 + 1);
  if (grid.periodic_x) {
    g.ci0 = 0;
    g.ci1 = grid.nx - 1;
  }
  if (grid.periodic_y) {
    g.cj0 = 0;
    g.cj1 = grid.ny - 1;
  }
  const int pw = g.ci1 - g.ci0 + 3;
  g.padded_overlap.assign(static_cast<std::size_t>(pw) * (g.cj1 - g.cj0 + 3), 0.0);
  for (std::size_t q = 0; q < g.nodes.size(); ++q) {
    const int i = static_cast<int>(g.nodes[q] % static_cast<std::size_t>(grid.nx));
    const int j = static_cast<int>(g.nodes[q] / static_cast<std::size_t>(grid.nx));
    g.padded_overlap[static_cast<std::size_t>(j - g.cj0 + 1) * pw + (i - g.ci0 + 1)] = g.overlap[q];
  }
}

}  // namespace

ProbeWindowGeometry WindowOnGrid(const Probe& p, const Grid& grid) {
  ProbeWindowGeometry g = WindowBounds(p, grid);
  const double dx = grid.dx(), dy = grid.dy();
  const int i0 = std::clamp(static_cast<int>(std::floor(g.x0_m / dx)), 0, grid.nx - 1);
  const int i1 = std::clamp(static_cast<int>(std::ceil(g.x1_m / dx)) - 1, 0, grid.nx - 1);
  const int j0 = std::clamp(static_cast<int>(std::floor(g.y0_m / dy)), 0, grid.ny - 1);
  const int j1 = std::clamp(static_cast<int>(std::ceil(g.y1_m / dy)) - 1, 0, grid.ny - 1);
  const double cell_area = dx * dy;
  for (int j = j0; j <= j1; ++j) {
    for (int i = i0; i <= i1; ++i) {
      const double cx0 = i * dx, cx1 = (i + 1) * dx, cy0 = j * dy, cy1 = (j + 1) * dy;
      double a = 0;
      if (p.window == ProbeWindow::kDisc) {
        a = DiscInRectangle(p.x_m, p.y_m, p.radius_m, cx0, cx1, cy0, cy1);
      } else {
        a = Overlap1D(g.x0_m, g.x1_m, cx0, cx1) * Overlap1D(g.y0_m, g.y1_m, cy0, cy1);
      }
      if (!(a > 0)) continue;
      g.nodes.push_back(grid.cell(i, j));
      g.overlap.push_back(a / cell_area);
      g.area_m2 += a;
    }
  }
  SetDepositSearchBox(g, grid, i0, i1, j0, j1);
  return g;
}

double CountingVarianceOfEpsS(double mean_parcels, double poisson_var_parcels,
                              double real_per_parcel, double window_area_m2, double d_p,
                              DepthModel model, double depth_m, double eps_s_max) {
  if (!(mean_parcels > 0) || !(poisson_var_parcels > 0) || !(window_area_m2 > 0)) return 0.0;
  const auto eps_of = [&](double parcels) {
    return std::min(eps_s_max, SolidsFractionOfCell(parcels * real_per_parcel, window_area_m2, d_p,
                                                    model, depth_m));
  };
  if (model == DepthModel::kSlab) {
    // Linear: eps_s = c x parcels, so the variance is c^2 times the count's (exact), unless the
    // packing bound would cut it.
    const double c = eps_of(1.0);
    if (c * mean_parcels < eps_s_max) return c * c * poisson_var_parcels;
  }
  const double n_eff = mean_parcels * mean_parcels / poisson_var_parcels;
  const double unit = poisson_var_parcels / mean_parcels;  // parcels per independent unit
  // E f and E f^2 over N ~ Poisson(n_eff), summed from the mode outwards until the terms vanish.
  const auto mode = static_cast<long>(std::floor(n_eff));
  const double log_mode_p = mode * std::log(n_eff) - n_eff - std::lgamma(mode + 1.0);
  double m1 = 0, m2 = 0;
  for (int dir : {1, -1}) {
    double log_p = log_mode_p;
    for (long k = dir > 0 ? mode : mode - 1; k >= 0; k += dir) {
      if (dir < 0) {
        log_p -= std::log(n_eff) - std::log(static_cast<double>(k + 1));
      } else if (k > mode) {
        log_p += std::log(n_eff) - std::log(static_cast<double>(k));
      }
      const double pk = std::exp(log_p);
      const double f = eps_of(unit * static_cast<double>(k));
      m1 += pk * f;
      m2 += pk * f * f;
      if (pk < 1e-17 && std::abs(static_cast<double>(k) - n_eff) > 10.0 * std::sqrt(n_eff) + 10)
        break;
    }
  }
  return std::max(0.0, m2 - m1 * m1);
}

RiserSampler::RiserSampler(const CaseParams& params, const Grid& grid)
    : params_(params),
      grid_(grid),
      next_sample_(params.averaging_start_s),
      hist_u_(MakeHistogram(-5.0, 5.0, 0.1)),
      hist_v_(MakeHistogram(-5.0, 15.0, 0.1)),
      theta_(MakeBins(params.eps_s_max)),
      fc_(MakeBins(params.eps_s_max)),
      fc_g0_one_(MakeBins(params.eps_s_max)),
      fc_ktgf_(MakeBins(params.eps_s_max)),
      theta_dsmc_(MakeBins(params.eps_s_max)),
      fc_dsmc_(MakeBins(params.eps_s_max)),
      fc_g0_one_dsmc_(MakeBins(params.eps_s_max)),
      fc_ktgf_dsmc_(MakeBins(params.eps_s_max)),
      point_moments_since_s_(params.averaging_start_s) {
  deposit_ = CellCentreLattice(grid, params.scene == Scene::kPeriodicBox ? ParcelBoundary::kPeriodic
                                                                         : ParcelBoundary::kRiser);
  for (const auto& p : params.probes) {
    ProbeSignal s;
    s.name = p.name;
    s.x_m = p.x_m;
    s.y_m = p.y_m;
    s.window = p.window;
    s.averaging = p.averaging;
    s.geometry = WindowOnGrid(p, grid);
    probes_.push_back(std::move(s));
  }
  acc_.resize(probes_.size());
  const std::size_t n = grid.cells();
  for (auto* v : {&n_, &su_, &sv_, &suu_, &svv_, &sum_eps_, &sum_ug_x_, &sum_ug_y_, &sum_p_,
                  &sum_pu_, &sum_pv_, &sum_n_, &sum_drag_y_}) {
    v->assign(n, 0.0);
  }
  sum_wall_shear_.assign(static_cast<std::size_t>(grid.ny), 0.0);
}

std::size_t RiserSampler::CellOf(double x, double y) const {
  const int i = std::clamp(static_cast<int>(std::floor(x / grid_.dx())), 0, grid_.nx - 1);
  const int j = std::clamp(static_cast<int>(std::floor(y / grid_.dy())), 0, grid_.ny - 1);
  return grid_.cell(i, j);
}

void RiserSampler::AfterStep(double t_s, double dt_s, const GasFields& fields,
                             const Parcels& parcels, const DsmcCollisions* dsmc) {
  // A small tolerance so that sample times that are whole multiples of dt are not missed.
  const double tol = 1e-9 * std::max(1.0, t_s);
  if (params_.snapshot_interval_s > 0 && t_s + tol >= next_snapshot_) {
    TakeSnapshot(t_s, fields, parcels);
    while (next_snapshot_ <= t_s + tol) next_snapshot_ += params_.snapshot_interval_s;
  }
  if (params_.sample_rate_hz > 0) {
    const double interval = 1.0 / params_.sample_rate_hz;
    const bool sampling = t_s + tol >= next_sample_;
    // The first sample's box-car opens one interval before it; every later one right after the
    // sample before it, so each step counts in exactly one sample.
    if (!accumulating_ && t_s + tol > next_sample_ - interval) accumulating_ = true;
    if (accumulating_) AccumulateProbes(dt_s, sampling, parcels, dsmc);
    if (sampling) {
      Sample(t_s, dt_s, fields, parcels, dsmc);
      SampleProbes();
      while (next_sample_ <= t_s + tol) next_sample_ += interval;
    }
  }
}

// One probe's window sums of one step: each parcel's weight is the deposit's Eq. (27) weights
// (StencilAt's, node by node) times the nodes' overlaps; a parcel of weight w adds w real-per-
// parcel particles to the sums and to its share in the accumulator.
struct RiserSampler::WindowSums {
  const ProbeWindowGeometry& g;
  const Lattice& deposit;
  const Parcels& parcels;
  ProbeAccumulator& a;
  double w_step;             // the step's box-car weight
  double weight_per_parcel;  // real particles per parcel
  int pw;                    // row length of g.padded_overlap
  double solids = 0, su = 0, sv = 0, suu = 0, svv = 0;

  // The overlap of node (i, j), 0 outside the padded search box.
  double Overlap(int i, int j) const {
    if (i < g.ci0 - 1 || i > g.ci1 + 1 || j < g.cj0 - 1 || j > g.cj1 + 1) return 0.0;
    return g.padded_overlap[static_cast<std::size_t>(j - g.cj0 + 1) * pw + (i - g.ci0 + 1)];
  }
  void Add(std::size_t p, double w) {
    const double real = w * weight_per_parcel;
    solids += real;
    su += real * parcels.u[p];
    sv += real * parcels.v[p];
    suu += real * parcels.u[p] * parcels.u[p];
    svv += real * parcels.v[p] * parcels.v[p];
    a.Add(parcels.id[p], w_step * real);
  }
  void Visit(std::size_t p) {
    const AxisWeights ax = WeightsOnAxis(parcels.x[p], deposit.x);
    const AxisWeights ay = WeightsOnAxis(parcels.y[p], deposit.y);
    const double w = ax.w0 * ay.w0 * Overlap(ax.k0, ay.k0) + ax.w1 * ay.w0 * Overlap(ax.k1, ay.k0) +
                     ax.w0 * ay.w1 * Overlap(ax.k0, ay.k1) + ax.w1 * ay.w1 * Overlap(ax.k1, ay.k1);
    if (w > 0) Add(p, w);
  }
};

namespace {
int MaxThreads() {
#ifdef _OPENMP
  return omp_get_max_threads();
#else
  return 1;
#endif
}
int ThreadNum() {
#ifdef _OPENMP
  return omp_get_thread_num();
#else
  return 0;
#endif
}
}  // namespace

void RiserSampler::AccumulateProbes(double dt_s, bool sampling, const Parcels& parcels,
                                    const DsmcCollisions* dsmc) {
  // The parcels of cells [c0, c1] of one row: a contiguous range of sorted slots (the sort's keys
  // are row-major cells); without a sort, every parcel.
  const CellSort* sort = dsmc != nullptr ? &dsmc->sort() : nullptr;
  const bool sorted =
      sort != nullptr && sort->cells() == grid_.cells() && sort->order().size() == parcels.size();
  // The probes are independent (each sums its own window into its own accumulator, in slot
  // order), so they run on the threads in any order with the same bits.
  const auto probes = static_cast<std::ptrdiff_t>(probes_.size());
  const bool parallel = parcels.size() >= kParallelProbesMinParcels && probes > 1;
  scratch_w_.resize(static_cast<std::size_t>(parallel ? MaxThreads() : 1));
#pragma omp parallel for schedule(dynamic, 1) if (parallel)
  for (std::ptrdiff_t k = 0; k < probes; ++k) {
    ProbeSignal& pr = probes_[static_cast<std::size_t>(k)];
    if (pr.averaging == ProbeAveraging::kInstantaneous && !sampling) continue;
    const double w_step = pr.averaging == ProbeAveraging::kInstantaneous ? 1.0 : dt_s;
    const ProbeWindowGeometry& g = pr.geometry;
    ProbeAccumulator& a = acc_[static_cast<std::size_t>(k)];
    WindowSums sums{g, deposit_, parcels, a, w_step, params_.real_per_parcel, g.ci1 - g.ci0 + 3};
    if (sorted && sort->order_is_identity()) {
      VisitSortedRows(sums, *sort,
                      scratch_w_[static_cast<std::size_t>(parallel ? ThreadNum() : 0)]);
    } else if (sorted) {
      for (int j = g.cj0; j <= g.cj1; ++j) {
        const std::size_t b = sort->cell_begin(grid_.cell(g.ci0, j));
        const std::size_t e = sort->cell_end(grid_.cell(g.ci1, j));
        for (std::size_t slot = b; slot < e; ++slot) sums.Visit(sort->order()[slot]);
      }
    } else {
      VisitAllParcels(sums);
    }
    a.weight += w_step;
    a.solids += w_step * sums.solids;
    a.su += w_step * sums.su;
    a.sv += w_step * sums.sv;
    a.suu += w_step * sums.suu;
    a.svv += w_step * sums.svv;
  }
}

// Parcels in slot order (the sort's order is the identity): each row's slots in two passes, the
// weights of the parcels between interior nodes in a loop without branches (the padded box holds
// every node their stencils reach; written for the vectoriser, docs/performance.md), then the
// accumulation, with Visit's scalar rule for the rest (the wall and end half-strips). Both give a
// parcel the same weight.
void RiserSampler::VisitSortedRows(WindowSums& sums, const CellSort& sort,
                                   std::vector<double>& scratch) const {
  const ProbeWindowGeometry& g = sums.g;
  const int pw = sums.pw;
  const double* pad = g.padded_overlap.data();
  const double ix = deposit_.x.inv_h, ox = deposit_.x.offset, lx = deposit_.x.n - 1;
  const double iy = deposit_.y.inv_h, oy = deposit_.y.offset, ly = deposit_.y.n - 1;
  const double* px = sums.parcels.x.data();
  const double* py = sums.parcels.y.data();
  for (int j = g.cj0; j <= g.cj1; ++j) {
    const std::size_t b = sort.cell_begin(grid_.cell(g.ci0, j));
    const std::size_t e = sort.cell_end(grid_.cell(g.ci1, j));
    scratch.resize(e - b);
    double* wv = scratch.data();
#pragma omp simd
    for (std::size_t slot = b; slot < e; ++slot) {
      double tx = px[slot] * ix - ox, ty = py[slot] * iy - oy;
      const bool in = (tx >= 0.0) & (tx < lx) & (ty >= 0.0) & (ty < ly);
      tx = in ? tx : 0.0;
      ty = in ? ty : 0.0;
      const int kx = static_cast<int>(tx), ky = static_cast<int>(ty);
      const double fx = tx - kx, fy = ty - ky, gx = 1.0 - fx, gy = 1.0 - fy;
      const int q = (ky - g.cj0 + 1) * pw + (kx - g.ci0 + 1);
      const int q0 = in ? q : 0;
      const double w = gx * gy * pad[q0] + fx * gy * pad[q0 + 1] + gx * fy * pad[q0 + pw] +
                       fx * fy * pad[q0 + pw + 1];
      wv[slot - b] = in ? w : -1.0;  // -1: the scalar rule decides
    }
    for (std::size_t slot = b; slot < e; ++slot) {
      const double w = wv[slot - b];
      if (w < 0.0) {
        sums.Visit(slot);
      } else if (w > 0.0) {
        sums.Add(slot, w);
      }
    }
  }
}

// Without a sort: every parcel inside the search box, in parcel order.
void RiserSampler::VisitAllParcels(WindowSums& sums) const {
  const ProbeWindowGeometry& g = sums.g;
  const Parcels& parcels = sums.parcels;
  const double x0 = g.ci0 * grid_.dx(), x1 = (g.ci1 + 1) * grid_.dx();
  const double y0 = g.cj0 * grid_.dy(), y1 = (g.cj1 + 1) * grid_.dy();
  for (std::size_t p = 0; p < parcels.size(); ++p) {
    const double x = parcels.x[p], y = parcels.y[p];
    // Parcels beyond the grid deposit into its edge nodes: keep them when the box touches the
    // edge.
    const bool in_x = (x >= x0 || g.ci0 == 0) && (x < x1 || g.ci1 == grid_.nx - 1);
    const bool in_y = (y >= y0 || g.cj0 == 0) && (y < y1 || g.cj1 == grid_.ny - 1);
    if (in_x && in_y) sums.Visit(p);
  }
}

void RiserSampler::ProbeAccumulator::Add(std::uint64_t parcel, double value) {
  if (2 * (id.size() + 1) > table.size()) {
    // Grow (and rehash) to keep the table at most half full.
    table.assign(std::max<std::size_t>(64, 2 * table.size()), 0);
    for (std::size_t k = 0; k < id.size(); ++k) {
      std::size_t h = static_cast<std::size_t>(id[k] * 0x9e3779b97f4a7c15ULL) & (table.size() - 1);
      while (table[h] != 0) h = (h + 1) & (table.size() - 1);
      table[h] = static_cast<std::uint32_t>(k + 1);
    }
  }
  const std::size_t mask = table.size() - 1;
  std::size_t h = static_cast<std::size_t>(parcel * 0x9e3779b97f4a7c15ULL) & mask;
  while (table[h] != 0) {
    const std::size_t k = table[h] - 1;
    if (id[k] == parcel) {
      share[k] += value;
      return;
    }
    h = (h + 1) & mask;
  }
  table[h] = static_cast<std::uint32_t>(id.size() + 1);
  id.push_back(parcel);
  share.push_back(value);
}

void RiserSampler::ProbeAccumulator::Clear() {
  weight = solids = su = sv = suu = svv = 0;
  moments_valid = true;
  id.clear();
  share.clear();
  std::fill(table.begin(), table.end(), 0u);
}

void RiserSampler::SampleProbes() {
  for (std::size_t k = 0; k < probes_.size(); ++k) {
    ProbeSignal& pr = probes_[k];
    ProbeAccumulator& a = acc_[k];
    const double solids = a.weight > 0 ? a.solids / a.weight : 0.0;  // real particles
    const double eps = pr.geometry.area_m2 > 0
                           ? std::min(params_.eps_s_max,
                                      SolidsFractionOfCell(solids, pr.geometry.area_m2, params_.d_p,
                                                           params_.depth_model, params_.depth_m))
                           : 0.0;
    pr.eps_s.push_back(eps);
    pr.vp_x.push_back(a.solids > 0 ? a.su / a.solids : 0.0);
    pr.vp_y.push_back(a.solids > 0 ? a.sv / a.solids : 0.0);
    pr.parcels.push_back(solids / params_.real_per_parcel);
    // Each parcel's time-averaged window weight g = its share / (weight x real per parcel); the
    // squares added in the order the parcels were first seen.
    const double scale = a.weight > 0 ? 1.0 / (a.weight * params_.real_per_parcel) : 0.0;
    double var = 0;
    for (const double share : a.share) {
      const double g = share * scale;
      var += g * g;
    }
    pr.parcels_poisson_var.push_back(var);
    if (a.moments_valid) {
      pr.record.w += a.solids;
      pr.record.su += a.su;
      pr.record.sv += a.sv;
      pr.record.suu += a.suu;
      pr.record.svv += a.svv;
    }
    a.Clear();
  }
}

void RiserSampler::TakeSnapshot(double t_s, const GasFields& fields, const Parcels& parcels) {
  Snapshot s;
  s.time_s = t_s;
  s.eps_s.resize(grid_.cells());
  for (std::size_t c = 0; c < grid_.cells(); ++c) s.eps_s[c] = 1.0 - fields.eps_g[c];
  CellCentredGasVelocity(fields, s.ug_x, s.ug_y);
  s.vp_x.assign(grid_.cells(), 0.0);
  s.vp_y.assign(grid_.cells(), 0.0);
  std::vector<double> count(grid_.cells(), 0.0);
  for (std::size_t k = 0; k < parcels.size(); ++k) {
    const std::size_t c = CellOf(parcels.x[k], parcels.y[k]);
    count[c] += 1;
    s.vp_x[c] += parcels.u[k];
    s.vp_y[c] += parcels.v[k];
  }
  for (std::size_t c = 0; c < grid_.cells(); ++c) {
    if (count[c] > 0) {
      s.vp_x[c] /= count[c];
      s.vp_y[c] /= count[c];
    }
  }
  snapshots_.push_back(std::move(s));
}

void RiserSampler::Sample(double t_s, double dt_s, const GasFields& fields, const Parcels& parcels,
                          const DsmcCollisions* dsmc) {
  times_.push_back(t_s);
  CountParcels(parcels);
  std::vector<double> ugx, ugy;
  CellCentredGasVelocity(fields, ugx, ugy);
  SampleRows(fields, ugy);
  for (std::size_t c = 0; c < grid_.cells(); ++c) {
    const double eps_s = 1.0 - fields.eps_g[c];
    sum_eps_[c] += eps_s;
    sum_ug_x_[c] += ugx[c];
    sum_ug_y_[c] += ugy[c];
    sum_p_[c] += fields.p[c] - params_.outlet_pressure_pa;
    sum_drag_y_[c] += fields.drag_y[c];
    sum_pu_[c] += su_[c];
    sum_pv_[c] += sv_[c];
    sum_n_[c] += n_[c];
    if (n_[c] >= 2) SampleCellTemperature(c, eps_s, dt_s, dsmc);
  }
  if (!tracks_chosen_ && params_.tracked_parcels > 0 && parcels.size() > 0) ChooseTracks(parcels);
  if (!tracks_.empty()) RecordTracks(t_s, parcels);
}

// n_, su_, sv_, suu_, svv_: the parcel count and velocity moments of every cell; and the velocity
// histograms.
void RiserSampler::CountParcels(const Parcels& parcels) {
  std::fill(n_.begin(), n_.end(), 0.0);
  std::fill(su_.begin(), su_.end(), 0.0);
  std::fill(sv_.begin(), sv_.end(), 0.0);
  std::fill(suu_.begin(), suu_.end(), 0.0);
  std::fill(svv_.begin(), svv_.end(), 0.0);
  for (std::size_t k = 0; k < parcels.size(); ++k) {
    const std::size_t c = CellOf(parcels.x[k], parcels.y[k]);
    n_[c] += 1;
    su_[c] += parcels.u[k];
    sv_[c] += parcels.v[k];
    suu_[c] += parcels.u[k] * parcels.u[k];
    svv_[c] += parcels.v[k] * parcels.v[k];
    hist_u_.Add(parcels.u[k]);
    hist_v_.Add(parcels.v[k]);
  }
}

// Per row: the mean gauge pressure (p_axial_series_) and, with walls, the gas shear on the two
// walls from the cell-centred axial velocity ugy.
void RiserSampler::SampleRows(const GasFields& fields, const std::vector<double>& ugy) {
  const int nx = grid_.nx;
  const double dx = grid_.dx();
  for (int j = 0; j < grid_.ny; ++j) {
    double p_row = 0;
    for (int i = 0; i < nx; ++i) p_row += fields.p[grid_.cell(i, j)] - params_.outlet_pressure_pa;
    p_axial_series_.push_back(p_row / nx);
    if (!grid_.periodic_x) {
      double tau = 0;
      for (const int i : {0, nx - 1}) {
        const std::size_t c = grid_.cell(i, j);
        tau += (params_.mu_g + fields.mu_t[c]) * 2.0 * ugy[c] / dx;
      }
      sum_wall_shear_[static_cast<std::size_t>(j)] += tau;
    }
  }
}

// The granular temperature of cell c (at least two parcels) into theta_, and with DSMC its
// collision frequencies into fc_, fc_g0_one_ and the kinetic theory's fc_ktgf_.
void RiserSampler::SampleCellTemperature(std::size_t c, double eps_s, double dt_s,
                                         const DsmcCollisions* dsmc) {
  // Eq. (32): theta = sigma_y^2 / 3 + 2 sigma_x^2 / 3 with the (N-1) variances of the cell's
  // parcels (x lateral, y axial).
  const double n = n_[c];
  const double var_x = std::max(0.0, (suu_[c] - su_[c] * su_[c] / n) / (n - 1));
  const double var_y = std::max(0.0, (svv_[c] - sv_[c] * sv_[c] / n) / (n - 1));
  const double theta = var_y / 3.0 + 2.0 * var_x / 3.0;
  theta_.Add(eps_s, theta);
  if (dsmc == nullptr || !(dt_s > 0)) return;
  const auto& cc = dsmc->cell_counters();
  const double per_parcel = 1.0 / (n * dt_s);
  fc_.Add(eps_s, cc.parcel_collisions[c] * per_parcel);
  fc_g0_one_.Add(eps_s, cc.parcel_collisions_g0_one[c] * per_parcel);
  // Eq. (33): f_c = 6.77 (eps_s / d) g0 sqrt(theta), per particle; at or above packing g0 is
  // taken at 0.999 of it.
  const auto ktgf = [&](double eps) {
    const double e = eps < params_.eps_s_max ? eps : 0.999 * params_.eps_s_max;
    const double g0 = RadialDistributionG0(e, params_.eps_s_max);
    return 6.77 * eps / params_.d_p * g0 * std::sqrt(theta);
  };
  fc_ktgf_.Add(eps_s, ktgf(eps_s));
  // The same on the DSMC's own eps_s of the cell (its count; Fig. 13 like with like).
  const double eps_d = cc.eps_s[c];
  theta_dsmc_.Add(eps_d, theta);
  fc_dsmc_.Add(eps_d, cc.parcel_collisions[c] * per_parcel);
  fc_g0_one_dsmc_.Add(eps_d, cc.parcel_collisions_g0_one[c] * per_parcel);
  fc_ktgf_dsmc_.Add(eps_d, ktgf(eps_d));
}

PointTemperature PointGranularTemperature(const ProbeSignal::VelocityMoments& m) {
  PointTemperature t;
  if (!(m.w > 0)) return t;
  t.mean_u = m.su / m.w;
  t.mean_v = m.sv / m.w;
  // Weighted moments: the weights are real particles x time, so the (N-1) correction of the
  // paper's sigma has no N; records hold thousands of parcel-samples, where it is below 1e-3.
  const double var_u = std::max(0.0, m.suu / m.w - t.mean_u * t.mean_u);
  const double var_v = std::max(0.0, m.svv / m.w - t.mean_v * t.mean_v);
  t.sigma_u = std::sqrt(var_u);
  t.sigma_v = std::sqrt(var_v);
  t.theta = var_v / 3.0 + 2.0 * var_u / 3.0;
  return t;
}

// Tracks: the parcels present at the first sample, chosen evenly over their ids.
void RiserSampler::ChooseTracks(const Parcels& parcels) {
  std::vector<std::uint64_t> ids(parcels.id.begin(), parcels.id.end());
  std::sort(ids.begin(), ids.end());
  const std::size_t want = std::min<std::size_t>(params_.tracked_parcels, ids.size());
  for (std::size_t k = 0; k < want; ++k) {
    Track tr;
    tr.id = ids[k * ids.size() / want];
    tracks_.push_back(std::move(tr));
  }
  tracks_chosen_ = true;
}

// Appends the position and velocity of every tracked parcel still present.
void RiserSampler::RecordTracks(double t_s, const Parcels& parcels) {
  // Map id -> slot for the tracked ids only (sorted ids, binary search).
  std::vector<std::pair<std::uint64_t, std::size_t>> want;
  for (std::size_t t = 0; t < tracks_.size(); ++t) want.push_back({tracks_[t].id, t});
  std::sort(want.begin(), want.end());
  for (std::size_t k = 0; k < parcels.size(); ++k) {
    const auto it =
        std::lower_bound(want.begin(), want.end(), std::make_pair(parcels.id[k], std::size_t{0}));
    if (it != want.end() && it->first == parcels.id[k]) {
      Track& tr = tracks_[it->second];
      tr.t.push_back(t_s);
      tr.x.push_back(parcels.x[k]);
      tr.y.push_back(parcels.y[k]);
      tr.vx.push_back(parcels.u[k]);
      tr.vy.push_back(parcels.v[k]);
    }
  }
}

namespace {
std::vector<double> Divide(const std::vector<double>& a, double n) {
  std::vector<double> out(a.size(), 0.0);
  if (n <= 0) return out;
  for (std::size_t k = 0; k < a.size(); ++k) out[k] = a[k] / n;
  return out;
}
std::vector<double> Ratio(const std::vector<double>& a, const std::vector<double>& b) {
  std::vector<double> out(a.size(), 0.0);
  for (std::size_t k = 0; k < a.size(); ++k) out[k] = b[k] > 0 ? a[k] / b[k] : 0.0;
  return out;
}
}  // namespace

std::vector<double> RiserSampler::MeanEpsS() const {
  return Divide(sum_eps_, static_cast<double>(times_.size()));
}
std::vector<double> RiserSampler::MeanGasVelocityX() const {
  return Divide(sum_ug_x_, static_cast<double>(times_.size()));
}
std::vector<double> RiserSampler::MeanGasVelocityY() const {
  return Divide(sum_ug_y_, static_cast<double>(times_.size()));
}
std::vector<double> RiserSampler::MeanGasPressure() const {
  return Divide(sum_p_, static_cast<double>(times_.size()));
}
std::vector<double> RiserSampler::MeanDragY() const {
  return Divide(sum_drag_y_, static_cast<double>(times_.size()));
}
void RiserSampler::RecordWallImpulse(const std::vector<double>& cumulative) {
  if (times_.size() == wall_impulse_samples_) return;  // no sample since the last call
  if (wall_impulse_first_.empty()) wall_impulse_first_ = cumulative;
  wall_impulse_last_ = cumulative;
  wall_impulse_samples_ = times_.size();
}

std::vector<double> RiserSampler::MeanSolidsWallForce() const {
  const auto ny = static_cast<std::size_t>(grid_.ny);
  std::vector<double> f(ny, 0.0);
  if (times_.size() < 2 || wall_impulse_last_.size() != ny || wall_impulse_first_.size() != ny) {
    return f;
  }
  const double span = times_.back() - times_.front();
  const double depth = params_.depth_model == DepthModel::kSlab ? params_.depth_m : params_.d_p;
  const double volume = grid_.width_m * grid_.dy() * depth;
  for (std::size_t j = 0; j < ny; ++j) {
    f[j] = (wall_impulse_last_[j] - wall_impulse_first_[j]) / span / volume;
  }
  return f;
}

std::vector<double> RiserSampler::MeanWallShear() const {
  return Divide(sum_wall_shear_, static_cast<double>(times_.size()));
}
std::vector<double> RiserSampler::MeanParcelVelocityX() const { return Ratio(sum_pu_, sum_n_); }
std::vector<double> RiserSampler::MeanParcelVelocityY() const { return Ratio(sum_pv_, sum_n_); }
std::vector<double> RiserSampler::MeanParcels() const {
  return Divide(sum_n_, static_cast<double>(times_.size()));
}

}  // namespace riser::solver

namespace riser::solver {

namespace {
void SaveBins(StateWriter& w, const std::string& name, const EpsBinned& b) {
  w.PutDoubles(name + "/sum", b.sum);
  w.PutDoubles(name + "/count", b.count);
}
void LoadBins(const StateReader& r, const std::string& name, EpsBinned& b) {
  b.sum = r.GetDoubles(name + "/sum");
  b.count = r.GetDoubles(name + "/count");
}
void SaveHist(StateWriter& w, const std::string& name, const Histogram& h) {
  w.PutDoubles(name + "/counts", h.counts);
  w.PutDouble(name + "/sum", h.sum);
  w.PutDouble(name + "/sum2", h.sum2);
  w.PutDouble(name + "/n", h.n);
}
void LoadHist(const StateReader& r, const std::string& name, int layout, Histogram& h) {
  h.counts = r.GetDoubles(name + "/counts");
  if (layout == 1) {  // the moments packed as (sum, sum2, n)
    const auto m = r.GetDoubles(name + "/moments");
    h.sum = m.at(0);
    h.sum2 = m.at(1);
    h.n = m.at(2);
    return;
  }
  h.sum = r.GetDouble(name + "/sum");
  h.sum2 = r.GetDouble(name + "/sum2");
  h.n = r.GetDouble(name + "/n");
}
}  // namespace

// The sampler's state lives under "sampler/" as named entries. Layout 3 (the one written) stores
// each scalar under its own name; layout 2 lacked the probes' second velocity moments and the
// bins on the DSMC's eps_s, and layout 1 also packed the next sample and snapshot times, each
// probe's accumulator sums and each histogram's moments into arrays by position. Both are still
// read: everything they hold resumes with the same bits, and what they lack starts empty at the
// restart (point_moments_since_s says from when the record moments count).

void RiserSampler::Save(StateWriter& w) const {
  const std::string s = "sampler/";
  w.PutInt(s + "layout", kStateLayout);
  w.PutDouble(s + "next_sample_s", next_sample_);
  w.PutDouble(s + "next_snapshot_s", next_snapshot_);
  w.PutDoubles(s + "times", times_);
  SaveProbes(w, s);
  w.PutInt(s + "probes_accumulating", accumulating_ ? 1 : 0);
  w.PutInt(s + "tracks_chosen", tracks_chosen_ ? 1 : 0);
  SaveTracks(w, s);
  SaveSnapshots(w, s);
  w.PutDoubles(s + "sum_eps", sum_eps_);
  w.PutDoubles(s + "sum_ug_x", sum_ug_x_);
  w.PutDoubles(s + "sum_ug_y", sum_ug_y_);
  w.PutDoubles(s + "sum_p", sum_p_);
  w.PutDoubles(s + "sum_drag_y", sum_drag_y_);
  w.PutDoubles(s + "sum_wall_shear", sum_wall_shear_);
  w.PutDoubles(s + "p_axial_series", p_axial_series_);
  w.PutDoubles(s + "wall_impulse_first", wall_impulse_first_);
  w.PutDoubles(s + "wall_impulse_last", wall_impulse_last_);
  w.PutInt(s + "wall_impulse_samples", static_cast<std::int64_t>(wall_impulse_samples_));
  w.PutDoubles(s + "sum_pu", sum_pu_);
  w.PutDoubles(s + "sum_pv", sum_pv_);
  w.PutDoubles(s + "sum_n", sum_n_);
  SaveHist(w, s + "hist_u", hist_u_);
  SaveHist(w, s + "hist_v", hist_v_);
  SaveBins(w, s + "theta", theta_);
  SaveBins(w, s + "fc", fc_);
  SaveBins(w, s + "fc_g0_one", fc_g0_one_);
  SaveBins(w, s + "fc_ktgf", fc_ktgf_);
  SaveBins(w, s + "theta_dsmc_eps", theta_dsmc_);
  SaveBins(w, s + "fc_dsmc_eps", fc_dsmc_);
  SaveBins(w, s + "fc_g0_one_dsmc_eps", fc_g0_one_dsmc_);
  SaveBins(w, s + "fc_ktgf_dsmc_eps", fc_ktgf_dsmc_);
  w.PutDouble(s + "point_moments_since_s", point_moments_since_s_);
}

void RiserSampler::SaveProbes(StateWriter& w, const std::string& s) const {
  for (std::size_t k = 0; k < probes_.size(); ++k) {
    const std::string p = s + "probe/" + std::to_string(k) + "/";
    w.PutDoubles(p + "eps_s", probes_[k].eps_s);
    w.PutDoubles(p + "vp_x", probes_[k].vp_x);
    w.PutDoubles(p + "vp_y", probes_[k].vp_y);
    w.PutDoubles(p + "parcels", probes_[k].parcels);
    w.PutDoubles(p + "parcels_poisson_var", probes_[k].parcels_poisson_var);
    const ProbeAccumulator& a = acc_[k];
    w.PutDouble(p + "acc_weight", a.weight);
    w.PutDouble(p + "acc_solids", a.solids);
    w.PutDouble(p + "acc_su", a.su);
    w.PutDouble(p + "acc_sv", a.sv);
    w.PutDouble(p + "acc_suu", a.suu);
    w.PutDouble(p + "acc_svv", a.svv);
    const auto& m = probes_[k].record;
    w.PutDoubles(p + "record_moments", {m.w, m.su, m.sv, m.suu, m.svv});
    w.PutU64s(p + "acc_id", a.id);
    w.PutDoubles(p + "acc_share", a.share);
  }
}

void RiserSampler::SaveTracks(StateWriter& w, const std::string& s) const {
  std::vector<std::uint64_t> ids;
  for (const auto& t : tracks_) ids.push_back(t.id);
  w.PutU64s(s + "track_ids", ids);
  for (std::size_t k = 0; k < tracks_.size(); ++k) {
    const std::string p = s + "track/" + std::to_string(k) + "/";
    w.PutDoubles(p + "t", tracks_[k].t);
    w.PutDoubles(p + "x", tracks_[k].x);
    w.PutDoubles(p + "y", tracks_[k].y);
    w.PutDoubles(p + "vx", tracks_[k].vx);
    w.PutDoubles(p + "vy", tracks_[k].vy);
  }
}

void RiserSampler::SaveSnapshots(StateWriter& w, const std::string& s) const {
  w.PutInt(s + "snapshots", static_cast<std::int64_t>(snapshots_.size()));
  for (std::size_t k = 0; k < snapshots_.size(); ++k) {
    const std::string p = s + "snapshot/" + std::to_string(k) + "/";
    w.PutDouble(p + "time", snapshots_[k].time_s);
    w.PutDoubles(p + "eps_s", snapshots_[k].eps_s);
    w.PutDoubles(p + "ug_x", snapshots_[k].ug_x);
    w.PutDoubles(p + "ug_y", snapshots_[k].ug_y);
    w.PutDoubles(p + "vp_x", snapshots_[k].vp_x);
    w.PutDoubles(p + "vp_y", snapshots_[k].vp_y);
  }
}

void RiserSampler::Load(const StateReader& r) {
  const std::string s = "sampler/";
  const int layout = r.Has(s + "layout") ? static_cast<int>(r.GetInt(s + "layout")) : 1;
  if (layout < 1 || layout > kStateLayout) {
    throw std::runtime_error("checkpoint: sampler/layout = " + std::to_string(layout) +
                             ": this build reads layouts 1 to " + std::to_string(kStateLayout) +
                             " (a checkpoint of a newer riser?)");
  }
  if (layout == 1) {
    const auto next = r.GetDoubles(s + "next");
    next_sample_ = next.at(0);
    next_snapshot_ = next.at(1);
  } else {
    next_sample_ = r.GetDouble(s + "next_sample_s");
    next_snapshot_ = r.GetDouble(s + "next_snapshot_s");
  }
  times_ = r.GetDoubles(s + "times");
  LoadProbes(r, s, layout);
  accumulating_ = r.GetInt(s + "probes_accumulating") != 0;
  tracks_chosen_ = r.GetInt(s + "tracks_chosen") != 0;
  LoadTracks(r, s);
  LoadSnapshots(r, s);
  sum_eps_ = r.GetDoubles(s + "sum_eps");
  sum_ug_x_ = r.GetDoubles(s + "sum_ug_x");
  sum_ug_y_ = r.GetDoubles(s + "sum_ug_y");
  sum_p_ = r.GetDoubles(s + "sum_p");
  sum_drag_y_ = r.GetDoubles(s + "sum_drag_y");
  sum_wall_shear_ = r.GetDoubles(s + "sum_wall_shear");
  p_axial_series_ = r.GetDoubles(s + "p_axial_series");
  wall_impulse_first_ = r.GetDoubles(s + "wall_impulse_first");
  wall_impulse_last_ = r.GetDoubles(s + "wall_impulse_last");
  wall_impulse_samples_ = static_cast<std::size_t>(r.GetInt(s + "wall_impulse_samples"));
  sum_pu_ = r.GetDoubles(s + "sum_pu");
  sum_pv_ = r.GetDoubles(s + "sum_pv");
  sum_n_ = r.GetDoubles(s + "sum_n");
  LoadHist(r, s + "hist_u", layout, hist_u_);
  LoadHist(r, s + "hist_v", layout, hist_v_);
  LoadBins(r, s + "theta", theta_);
  LoadBins(r, s + "fc", fc_);
  LoadBins(r, s + "fc_g0_one", fc_g0_one_);
  LoadBins(r, s + "fc_ktgf", fc_ktgf_);
  if (layout >= 3) {
    LoadBins(r, s + "theta_dsmc_eps", theta_dsmc_);
    LoadBins(r, s + "fc_dsmc_eps", fc_dsmc_);
    LoadBins(r, s + "fc_g0_one_dsmc_eps", fc_g0_one_dsmc_);
    LoadBins(r, s + "fc_ktgf_dsmc_eps", fc_ktgf_dsmc_);
    point_moments_since_s_ = r.GetDouble(s + "point_moments_since_s");
  } else {
    // Layouts 1 and 2 kept neither the DSMC-eps bins nor the record moments: both start empty
    // here, and the record moments say from when they count.
    for (auto* b : {&theta_dsmc_, &fc_dsmc_, &fc_g0_one_dsmc_, &fc_ktgf_dsmc_}) {
      std::fill(b->sum.begin(), b->sum.end(), 0.0);
      std::fill(b->count.begin(), b->count.end(), 0.0);
    }
    bool open = false;
    for (const auto& a : acc_) open = open || a.weight > 0;
    point_moments_since_s_ = times_.empty() ? params_.averaging_start_s
                             : open         ? next_sample_
                                            : times_.back();
  }
}

void RiserSampler::LoadProbes(const StateReader& r, const std::string& s, int layout) {
  for (std::size_t k = 0; k < probes_.size(); ++k) {
    const std::string p = s + "probe/" + std::to_string(k) + "/";
    probes_[k].eps_s = r.GetDoubles(p + "eps_s");
    probes_[k].vp_x = r.GetDoubles(p + "vp_x");
    probes_[k].vp_y = r.GetDoubles(p + "vp_y");
    probes_[k].parcels = r.GetDoubles(p + "parcels");
    probes_[k].parcels_poisson_var = r.GetDoubles(p + "parcels_poisson_var");
    ProbeAccumulator& a = acc_[k];
    if (layout == 1) {  // (weight, solids, su, sv)
      const auto acc = r.GetDoubles(p + "acc");
      a.weight = acc.at(0);
      a.solids = acc.at(1);
      a.su = acc.at(2);
      a.sv = acc.at(3);
    } else {
      a.weight = r.GetDouble(p + "acc_weight");
      a.solids = r.GetDouble(p + "acc_solids");
      a.su = r.GetDouble(p + "acc_su");
      a.sv = r.GetDouble(p + "acc_sv");
    }
    // Layouts 1 and 2 had no second moments: the record restarts empty after the open sample,
    // which it leaves out.
    a.suu = layout >= 3 ? r.GetDouble(p + "acc_suu") : 0.0;
    a.svv = layout >= 3 ? r.GetDouble(p + "acc_svv") : 0.0;
    a.moments_valid = layout >= 3 || a.weight == 0;
    ProbeSignal::VelocityMoments m;
    if (layout >= 3) {
      const auto rm = r.GetDoubles(p + "record_moments");
      m = {rm.at(0), rm.at(1), rm.at(2), rm.at(3), rm.at(4)};
    }
    probes_[k].record = m;
    const auto ids = r.GetU64s(p + "acc_id");
    const auto shares = r.GetDoubles(p + "acc_share");
    a.id.clear();
    a.share.clear();
    std::fill(a.table.begin(), a.table.end(), 0u);
    for (std::size_t q = 0; q < ids.size(); ++q) a.Add(ids[q], shares.at(q));
  }
}

void RiserSampler::LoadTracks(const StateReader& r, const std::string& s) {
  const auto ids = r.GetU64s(s + "track_ids");
  tracks_.assign(ids.size(), Track{});
  for (std::size_t k = 0; k < ids.size(); ++k) {
    const std::string p = s + "track/" + std::to_string(k) + "/";
    tracks_[k].id = ids[k];
    tracks_[k].t = r.GetDoubles(p + "t");
    tracks_[k].x = r.GetDoubles(p + "x");
    tracks_[k].y = r.GetDoubles(p + "y");
    tracks_[k].vx = r.GetDoubles(p + "vx");
    tracks_[k].vy = r.GetDoubles(p + "vy");
  }
}

void RiserSampler::LoadSnapshots(const StateReader& r, const std::string& s) {
  snapshots_.assign(static_cast<std::size_t>(r.GetInt(s + "snapshots")), Snapshot{});
  for (std::size_t k = 0; k < snapshots_.size(); ++k) {
    const std::string p = s + "snapshot/" + std::to_string(k) + "/";
    snapshots_[k].time_s = r.GetDouble(p + "time");
    snapshots_[k].eps_s = r.GetDoubles(p + "eps_s");
    snapshots_[k].ug_x = r.GetDoubles(p + "ug_x");
    snapshots_[k].ug_y = r.GetDoubles(p + "ug_y");
    snapshots_[k].vp_x = r.GetDoubles(p + "vp_x");
    snapshots_[k].vp_y = r.GetDoubles(p + "vp_y");
  }
}

}  // namespace riser::solver
