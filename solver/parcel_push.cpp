#include "solver/parcel_push.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

#if defined(__AVX2__)
#include <immintrin.h>
#endif

#include "solver/errors.h"
#include "solver/inflow.h"
#include "solver/parcel_boundary.h"
#include "solver/parcel_series.h"
#include "solver/porosity.h"
#include "solver/rng.h"

namespace riser::solver {

namespace {

// Two lattice axes with the same nodes (spacing, offset, count); they may differ in edge rule.
bool SameNodes(const LatticeAxis& a, const LatticeAxis& b) {
  return a.h == b.h && a.inv_h == b.inv_h && a.offset == b.offset && a.n == b.n;
}

}  // namespace

ParcelPushConfig ParcelPushConfig::FromCase(const CaseParams& c) {
  ParcelPushConfig p;
  p.d_p = c.d_p;
  p.rho_s = c.rho_s;
  p.rho_g = c.rho_g;
  p.mu_g = c.mu_g;
  p.gravity = c.gravity;
  p.real_per_parcel = c.real_per_parcel;
  p.depth_model = c.depth_model;
  p.depth_m = c.depth_m;
  p.eps_s_max = c.eps_s_max;
  p.rotation = c.models.rotation;
  p.two_way_coupling = c.models.two_way_coupling;
  p.deposit_solids = true;
  p.integration = c.models.drag_integration;
  p.wall = WallLaw{c.models.wall_restitution, c.e_pw, c.e_pw_t};
  p.boundary = c.scene == Scene::kPeriodicBox ? ParcelBoundary::kPeriodic : ParcelBoundary::kRiser;
  p.wall_tangential_rule = EdgeRule::kNoSlipGhost;
  p.implied_hydrostatic_buoyancy = c.scene == Scene::kPeriodicBox;
  p.inflow_parcels_per_s = c.scene == Scene::kRiser ? c.inflow_parcels_per_s : 0.0;
  p.inlet_velocity = c.inlet_velocity;
  p.seed = c.seed;
  return p;
}

Lattice CellCentreLattice(const Grid& grid, ParcelBoundary boundary) {
  const EdgeRule rule =
      boundary == ParcelBoundary::kPeriodic ? EdgeRule::kPeriodic : EdgeRule::kFold;
  return {{grid.dx(), 0.5, grid.nx, rule},
          {grid.dy(), 0.5, grid.ny, rule},
          static_cast<std::size_t>(grid.nx)};
}

ParcelPush::ParcelPush(const ParcelPushConfig& cfg, const Grid& grid, std::uint64_t next_id)
    : cfg_(cfg), grid_(grid) {
  const double dx = grid.dx();
  const double dy = grid.dy();
  const int nx = grid.nx;
  const int ny = grid.ny;
  const std::size_t sx = static_cast<std::size_t>(nx);
  if (cfg.boundary == ParcelBoundary::kPeriodic) {
    lat_u_ = {{dx, 0.0, nx, EdgeRule::kPeriodic}, {dy, 0.5, ny, EdgeRule::kPeriodic}, sx + 1};
    lat_v_ = {{dx, 0.5, nx, EdgeRule::kPeriodic}, {dy, 0.0, ny, EdgeRule::kPeriodic}, sx};
    lat_gy_ = lat_v_;
    lat_c_ = CellCentreLattice(grid, cfg.boundary);
  } else {
    lat_u_ = {
        {dx, 0.0, nx + 1, EdgeRule::kExtrapolate}, {dy, 0.5, ny, EdgeRule::kExtrapolate}, sx + 1};
    lat_v_ = {
        {dx, 0.5, nx, cfg.wall_tangential_rule}, {dy, 0.0, ny + 1, EdgeRule::kExtrapolate}, sx};
    lat_gy_ = {
        {dx, 0.5, nx, EdgeRule::kExtrapolate}, {dy, 0.0, ny + 1, EdgeRule::kExtrapolate}, sx};
    lat_c_ = CellCentreLattice(grid, cfg.boundary);
  }
  // Move evaluates shared axes once: the y-faces, dp/dy faces and cells have the same x nodes,
  // the y-faces and dp/dy faces the same y axis, the x-faces and cells the same y nodes.
  if (!SameNodes(lat_v_.x, lat_gy_.x) || !SameNodes(lat_v_.x, lat_c_.x) ||
      !SameNodes(lat_v_.y, lat_gy_.y) || lat_v_.y.rule != lat_gy_.y.rule ||
      !SameNodes(lat_u_.y, lat_c_.y) || lat_v_.stride != lat_gy_.stride) {
    throw std::logic_error("ParcelPush: staggered lattices do not share their nodes");
  }
  // The packet gathers read the four nodes of a parcel with indices in int, also for parcels they
  // leave to the scalar path (clamped to node 0), so every axis needs two nodes.
  const double nodes = static_cast<double>(sx + 1) * (static_cast<double>(ny) + 1.0);
  packet_gathers_ = cfg.packet_gathers && lat_u_.x.n >= 2 && lat_u_.y.n >= 2 && lat_v_.x.n >= 2 &&
                    lat_v_.y.n >= 2 && nodes < 0.5 * std::numeric_limits<int>::max();
  gather_backend_ = packet_gathers_ ? VectorGatherBackend() : GatherBackend::kPerParcel;
  particle_mass_ = cfg.rho_s * std::numbers::pi / 6.0 * cfg.d_p * cfg.d_p * cfg.d_p;
  parcel_mass_ = particle_mass_ * cfg.real_per_parcel;
  cell_volume_ = dx * dy * (cfg.depth_model == DepthModel::kSlab ? cfg.depth_m : cfg.d_p);
  eps_g_min_ = 1.0 - cfg.eps_s_max;
  spin_ = DennisRates(cfg.rho_s, cfg.rho_g, cfg.d_p, cfg.mu_g);
  state_.next_id = next_id;
  dpdx_.assign((sx + 1) * static_cast<std::size_t>(ny), 0.0);
  dpdy_.assign(sx * (static_cast<std::size_t>(ny) + 1), 0.0);
  solids_count_.assign(grid.cells(), 0.0);
}

void ParcelPush::ComputePressureGradient(const GasFields& f) {
  const int nx = grid_.nx;
  const int ny = grid_.ny;
  const double dx = grid_.dx();
  const double dy = grid_.dy();
  const bool periodic = cfg_.boundary == ParcelBoundary::kPeriodic;
  const auto p = [&](int i, int j) { return f.p[grid_.cell(i, j)]; };
  for (int j = 0; j < ny; ++j) {
    const std::size_t row = static_cast<std::size_t>(j) * (nx + 1);
    for (int i = 1; i < nx; ++i) dpdx_[row + i] = (p(i, j) - p(i - 1, j)) / dx;
    if (periodic) {
      dpdx_[row] = (p(0, j) - p(nx - 1, j)) / dx;
      dpdx_[row + nx] = dpdx_[row];
    } else {
      dpdx_[row] = nx > 1 ? dpdx_[row + 1] : 0.0;
      dpdx_[row + nx] = nx > 1 ? dpdx_[row + nx - 1] : 0.0;
    }
  }
  const std::size_t sx = static_cast<std::size_t>(nx);
  for (int j = 1; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) dpdy_[j * sx + i] = (p(i, j) - p(i, j - 1)) / dy;
  }
  for (int i = 0; i < nx; ++i) {
    if (periodic) {
      dpdy_[i] = (p(i, 0) - p(i, ny - 1)) / dy;
      dpdy_[ny * sx + i] = dpdy_[i];
    } else {
      dpdy_[i] = ny > 1 ? dpdy_[sx + i] : 0.0;
      dpdy_[ny * sx + i] = ny > 1 ? dpdy_[(ny - 1) * sx + i] : 0.0;
    }
  }
}

struct ParcelPush::MoveContext {
  GatherFields gather;  // the frozen gas fields at the step start
  StepConstants step;   // Eq. (12)-(17)
  bool periodic = false;
  double width = 0, height = 0;  // domain [m]
  double inv_dy_rows = 0;        // cell rows per metre, for the rebound's row
  double max_row = 0;            // last cell row
  // Reverse Eq. (27) of the drag (Eq. 10): the step-averaged drag J / dt of each real particle,
  // times the particles in the parcel, per cell volume, at the start-of-step position where the
  // gas was sampled; and the drag coefficient K likewise.
  bool deposit = false;
  double j_scale = 0;  // [1/(m^3 s)]
  double k_scale = 0;  // [1/m^3]
};

ParcelPush::MoveContext ParcelPush::MakeMoveContext(const GasFields& f, double dt) const {
  MoveContext mc;
  GatherFields& g = mc.gather;
  g.u_faces = lat_u_;
  g.v_faces = lat_v_;
  g.dpdy_faces = lat_gy_;
  g.cells = lat_c_;
  g.gas_u = f.u.data();
  g.gas_v = f.v.data();
  g.dpdx = dpdx_.data();
  g.dpdy = dpdy_.data();
  g.eps_g = f.eps_g.data();
  g.inv_rho_s = cfg_.buoyancy ? 1.0 / cfg_.rho_s : 0.0;
  g.gravity_net =
      cfg_.gravity * (cfg_.implied_hydrostatic_buoyancy ? 1.0 - cfg_.rho_g / cfg_.rho_s : 1.0);
  g.eps_g_min = eps_g_min_;
  StepConstants& c = mc.step;
  c.dt = dt;
  c.inv_dt = 1.0 / dt;
  c.m = particle_mass_;
  c.inv_m = 1.0 / particle_mass_;
  c.d_p = cfg_.d_p;
  c.rho_g = cfg_.rho_g;
  c.mu_g = cfg_.mu_g;
  c.integration = cfg_.integration;
  c.corrector_passes = cfg_.drag_corrector_passes;
  c.corrector_min_h = cfg_.drag_corrector_min_h;
  c.rotation = cfg_.rotation;
  c.spin = MakeSpinStep(spin_, dt);
  mc.periodic = cfg_.boundary == ParcelBoundary::kPeriodic;
  mc.width = grid_.width_m;
  mc.height = grid_.height_m;
  mc.inv_dy_rows = static_cast<double>(grid_.ny) / grid_.height_m;
  mc.max_row = static_cast<double>(grid_.ny - 1);
  mc.deposit = cfg_.two_way_coupling && dt > 0.0;
  mc.j_scale = mc.deposit ? cfg_.real_per_parcel / (cell_volume_ * dt) : 0.0;
  mc.k_scale = cfg_.real_per_parcel / cell_volume_;
  return mc;
}

void ParcelPush::Move(Parcels& P, const GasFields& f, double dt, std::uint64_t step,
                      double time_s) {
  ComputePressureGradient(f);
  const MoveContext mc = MakeMoveContext(f, dt);
  const std::size_t n = P.size();
  const std::size_t chunks = DepositChunkCount(n);
  drag_bands_.Resize(chunks);
  chunk_jx_.assign(chunks, 0.0);
  chunk_jy_.assign(chunks, 0.0);
  chunk_wall_.resize(chunks);
  for (auto& wc : chunk_wall_) wc.clear();
  std::uint64_t impacts = 0;
  std::uint64_t bad = 0;
  // Threads take whole chunks; a parcel's motion depends on its own data only, never on its
  // block, chunk or thread, and each chunk deposits into its own band.
  const std::ptrdiff_t nc = static_cast<std::ptrdiff_t>(chunks);
#pragma omp parallel for schedule(dynamic, 1) reduction(+ : impacts, bad) if (n > 2 * kDepositChunk)
  for (std::ptrdiff_t c = 0; c < nc; ++c) {
    MoveChunk(P, mc, static_cast<std::size_t>(c), impacts, bad);
  }
  FinishMove(impacts, bad, mc.deposit, step, time_s);
}

inline int ParcelPush::StoreParcel(Parcels& P, const MoveContext& mc, std::size_t c, std::size_t k,
                                   const ParcelBlock& b, int q, std::uint64_t& bad) {
  double x = b.new_x[q], y = b.new_y[q], u = b.new_u[q], v = b.new_v[q], w = b.new_omega[q];
  int hits = 0;
  if (mc.periodic) {
    x = WrapPeriodic(x, mc.width);
    y = WrapPeriodic(y, mc.height);
  } else {
    const double v_before = v;
    hits = ReflectAtSideWalls(x, u, v, mc.width, cfg_.wall);
    if (hits > 0) {
      w = 0.0;  // Sec. 3.6: spin set to zero at the wall
      const double row = std::floor(y * mc.inv_dy_rows);
      const auto j = static_cast<std::uint32_t>(std::clamp(row, 0.0, mc.max_row));
      chunk_wall_[c].emplace_back(j, v_before - v);
    }
  }
  // One test for the five components: a NaN or infinity in any makes the sum non-finite (it
  // also flags a state whose components reach 1e308, which has diverged too).
  if (!std::isfinite(x + y + u + v + w)) ++bad;
  P.x[k] = x;
  P.y[k] = y;
  P.u[k] = u;
  P.v[k] = v;
  P.omega[k] = w;
  return hits;
}

void ParcelPush::MoveChunk(Parcels& P, const MoveContext& mc, std::size_t c, std::uint64_t& impacts,
                           std::uint64_t& bad) {
  const std::size_t c0 = c * kDepositChunk;
  const std::size_t c1 = std::min(P.size(), c0 + kDepositChunk);
  const std::size_t stride = lat_c_.stride;
  double* band[3] = {nullptr, nullptr, nullptr};
  std::size_t shift = 0;
  if (mc.deposit) {
    shift = drag_bands_.Open(c, P.y.data(), c0, c1, lat_c_.y, stride, 3);
    for (int q = 0; q < 3; ++q) band[q] = drag_bands_.Field(c, q);
  }
  const ParcelState start{P.x.data(), P.y.data(), P.u.data(), P.v.data(), P.omega.data()};
  ParcelBlock b;
  double sum_jx = 0, sum_jy = 0;
  // Blocks of kDragBlock parcels: the gathers, the drag law and the step for the whole block,
  // then, in one pass in parcel order, each parcel's boundaries, state and drag deposit (one pass
  // rather than one per part: the block's arrays are read once).
  for (std::size_t first = c0; first < c1; first += kDragBlock) {
    const int nb = static_cast<int>(std::min<std::size_t>(kDragBlock, c1 - first));
    GatherBlock(gather_backend_, mc.gather, start, first, nb, b);
    DragCoefficientsOfBlock(mc.step, nb, b);
    StepBlock(mc.step, start, first, nb, b);
    for (int q = 0; q < nb; ++q) {
      impacts += static_cast<std::uint64_t>(StoreParcel(P, mc, c, first + q, b, q, bad));
      sum_jx += b.impulse_x[q];
      sum_jy += b.impulse_y[q];
      if (mc.deposit) {
        const double values[3] = {b.impulse_x[q] * mc.j_scale, b.impulse_y[q] * mc.j_scale,
                                  b.drag_rate[q] * mc.step.m * mc.k_scale};
        ScatterSlot(b, q, values, 3, band, shift, stride);
      }
    }
  }
  chunk_jx_[c] = sum_jx;
  chunk_jy_[c] = sum_jy;
}

void ParcelPush::FinishMove(std::uint64_t impacts, std::uint64_t bad, bool deposited,
                            std::uint64_t step, double time_s) {
  drag_deposited_ = deposited;
  state_.counters.wall_impacts += impacts;
  if (cfg_.boundary != ParcelBoundary::kPeriodic) {
    std::vector<double>& wi = state_.wall_impulse_y;
    wi.resize(static_cast<std::size_t>(grid_.ny), 0.0);
    for (const auto& wc : chunk_wall_) {
      for (const auto& [j, dv] : wc) wi[j] += dv * particle_mass_ * cfg_.real_per_parcel;
    }
  }
  if (bad > 0) {
    throw DivergenceError(std::to_string(bad) + " parcel(s) with a non-finite state", step, time_s);
  }
  // In chunk order: the same sum for any thread count.
  double tx = 0, ty = 0;
  for (std::size_t c = 0; c < chunk_jx_.size(); ++c) {
    tx += chunk_jx_[c];
    ty += chunk_jy_[c];
  }
  last_jx_total_ = tx * cfg_.real_per_parcel;
  last_jy_total_ = ty * cfg_.real_per_parcel;
}

void ParcelPush::DepositDrag(GasFields& f, double dt) {
  std::fill(f.drag_x.begin(), f.drag_x.end(), 0.0);
  std::fill(f.drag_y.begin(), f.drag_y.end(), 0.0);
  std::fill(f.drag_coeff.begin(), f.drag_coeff.end(), 0.0);
  if (!cfg_.two_way_coupling || !(dt > 0.0) || !drag_deposited_) return;
  double* const out[3] = {f.drag_x.data(), f.drag_y.data(), f.drag_coeff.data()};
  drag_bands_.AddTo(out, 3, lat_c_.stride);
}

namespace {

// The first k in [from, n) with y[k] > height or y[k] < 0 (n if none): Exchange's test, four
// parcels per AVX2 compare in the scan (a NaN y is neither, as in Exchange).
std::size_t FirstOutsideHeight(const double* y, std::size_t from, std::size_t n, double height) {
  std::size_t k = from;
#if defined(__AVX2__)
  const __m256d top = _mm256_set1_pd(height), zero = _mm256_setzero_pd();
  for (; k + 4 <= n; k += 4) {
    const __m256d yk = _mm256_loadu_pd(y + k);
    const int out = _mm256_movemask_pd(
        _mm256_or_pd(_mm256_cmp_pd(yk, top, _CMP_GT_OQ), _mm256_cmp_pd(yk, zero, _CMP_LT_OQ)));
    if (out != 0) return k + static_cast<std::size_t>(__builtin_ctz(static_cast<unsigned>(out)));
  }
#endif
  for (; k < n; ++k) {
    if (y[k] > height || y[k] < 0.0) return k;
  }
  return n;
}

}  // namespace

void ParcelPush::Exchange(Parcels& P, double dt, std::uint64_t step) {
  if (cfg_.boundary == ParcelBoundary::kPeriodic) return;
  ParcelCounters& c = state_.counters;
  const double height = grid_.height_m;
  // Outflow: serial sweep in parcel order; swap_remove moves the last parcel into the hole, which
  // is then examined in turn.
  for (std::size_t k = FirstOutsideHeight(P.y.data(), 0, P.size(), height); k < P.size();
       k = FirstOutsideHeight(P.y.data(), k, P.size(), height)) {
    if (P.y[k] > height) {
      ++c.parcels_out_top;
      c.mass_out_top_kg += parcel_mass_;
    } else {  // y < 0
      ++c.parcels_out_bottom;
      c.mass_out_bottom_kg += parcel_mass_;
    }
    P.swap_remove(k);
  }
  // Inflow: deterministic accumulator (inflow.h); lateral position uniform in (0, W) from the
  // kInflow stream keyed by (step, id).
  const double carry0 = state_.inflow_carry;
  const std::uint64_t n_in = InflowCount(state_.inflow_carry, cfg_.inflow_parcels_per_s, dt);
  if (n_in == 0) return;
  const CounterRng rng(cfg_.seed, RngPurpose::kInflow);
  const double width = grid_.width_m;
  for (std::uint64_t m = 1; m <= n_in; ++m) {
    const std::uint64_t id = state_.next_id++;
    const double x = std::fmin(width * rng.Uniform(step, id, 0), width);
    const double t_in = InflowTimeInside(m, carry0, cfg_.inflow_parcels_per_s, dt);
    const double y = std::fmin(std::fmax(cfg_.inlet_velocity * t_in, 0.0), height);
    P.push_back(x, y, 0.0, cfg_.inlet_velocity, 0.0, id);
    ++c.parcels_in;
    c.mass_in_kg += parcel_mass_;
  }
}

void ParcelPush::DepositSolids(const Parcels& P, GasFields& f) {
  if (!cfg_.deposit_solids) return;
  // Real particles per cell by reverse Eq. (27), in the fixed-order band deposit.
  DepositWeights(lat_c_, P.x.data(), P.y.data(), P.size(), cfg_.real_per_parcel, packet_gathers_,
                 solids_bands_);
  std::fill(solids_count_.begin(), solids_count_.end(), 0.0);
  double* const count[1] = {solids_count_.data()};
  solids_bands_.AddTo(count, 1, lat_c_.stride);
  const double area = grid_.dx() * grid_.dy();
  std::uint64_t hits = 0;
  for (std::size_t c = 0; c < solids_count_.size(); ++c) {
    const double eps_s =
        SolidsFractionOfCell(solids_count_[c], area, cfg_.d_p, cfg_.depth_model, cfg_.depth_m);
    double eps_g = 1.0 - eps_s;
    if (eps_g < eps_g_min_) {
      eps_g = eps_g_min_;
      ++hits;
    }
    f.eps_g[c] = eps_g;
  }
  state_.counters.eps_bound_hits += hits;
  state_.counters.eps_bound_hits_last = hits;
}

void ParcelPush::Step(Parcels& P, GasFields& f, double dt, std::uint64_t step, double time_s) {
  Move(P, f, dt, step, time_s);
  DepositDrag(f, dt);
  Exchange(P, dt, step);
  DepositSolids(P, f);
}

}  // namespace riser::solver
