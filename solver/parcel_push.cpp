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

#include "solver/drag_difelice.h"
#include "solver/errors.h"
#include "solver/inflow.h"
#include "solver/parcel_boundary.h"
#include "solver/parcel_motion.h"
#include "solver/porosity.h"
#include "solver/rng.h"

namespace riser::solver {

namespace {

// Two lattice axes with the same nodes (spacing, offset, count); they may differ in edge rule.
bool SameNodes(const LatticeAxis& a, const LatticeAxis& b) {
  return a.h == b.h && a.inv_h == b.inv_h && a.offset == b.offset && a.n == b.n;
}

// The node rows [lo, hi] that the cell-lattice stencils of py[k0..k1) touch (as StencilAt).
// Under every rule but kPeriodic the rows WeightsOnAxis picks, min(k0, k1) and max(k0, k1), never
// decrease with y, so the band is that of the lowest and the highest parcel: one min/max pass
// (in packets) and two evaluations instead of one per parcel. The same band, so the same bits.
// Periodic wrapping, and a NaN among the positions, take the parcel-by-parcel scan.
void RowsTouched(const double* py, std::size_t k0, std::size_t k1, const LatticeAxis& a, int& lo,
                 int& hi) {
  lo = a.n;
  hi = -1;
  if (k1 <= k0) return;
  if (a.rule != EdgeRule::kPeriodic) {
    double y_min = py[k0], y_max = py[k0], nan = 0.0;
#pragma omp simd reduction(min : y_min) reduction(max : y_max) reduction(+ : nan)
    for (std::size_t k = k0; k < k1; ++k) {
      y_min = py[k] < y_min ? py[k] : y_min;
      y_max = py[k] > y_max ? py[k] : y_max;
      nan += py[k] != py[k] ? 1.0 : 0.0;
    }
    if (nan == 0.0) {
      const AxisWeights w_lo = WeightsOnAxis(y_min, a);
      const AxisWeights w_hi = WeightsOnAxis(y_max, a);
      lo = std::min(w_lo.k0, w_lo.k1);
      hi = std::max(w_hi.k0, w_hi.k1);
      return;
    }
  }
  for (std::size_t k = k0; k < k1; ++k) {
    const AxisWeights w = WeightsOnAxis(py[k], a);
    lo = std::min(lo, std::min(w.k0, w.k1));
    hi = std::max(hi, std::max(w.k0, w.k1));
  }
}

// Eq. (27) gather of q at the stencil of first node i0 and weights w0..w3 between interior nodes
// (nodes i0, i0 + 1, i0 + row, i0 + row + 1): Gather's products and sum in Gather's order.
inline double GatherInterior(const double* q, int i0, int row, double w0, double w1, double w2,
                             double w3) {
  return w0 * q[i0] + w1 * q[i0 + 1] + w2 * q[i0 + row] + w3 * q[i0 + row + 1];
}

#if defined(__AVX2__)
// GatherInterior for four parcels with first nodes i[0..3]: each parcel's node pairs (q[i],
// q[i + 1]) and (q[i + row], q[i + row + 1]) by one 16-byte load each, transposed into the four
// node vectors, then GatherInterior's products and sum in its order, lane by lane (the same bits;
// without -ffp-contract the compiler fuses nothing, and intrinsics are never fused).
inline __m256d GatherInterior4(const double* q, const int* i, int row, __m256d w0, __m256d w1,
                               __m256d w2, __m256d w3) {
  const auto pairs = [q](int a, int b) {  // (q[a], q[a + 1], q[b], q[b + 1])
    return _mm256_insertf128_pd(_mm256_castpd128_pd256(_mm_loadu_pd(q + a)), _mm_loadu_pd(q + b),
                                1);
  };
  const __m256d r02 = pairs(i[0], i[2]), r13 = pairs(i[1], i[3]);
  const __m256d s02 = pairs(i[0] + row, i[2] + row), s13 = pairs(i[1] + row, i[3] + row);
  const __m256d n0 = _mm256_unpacklo_pd(r02, r13), n1 = _mm256_unpackhi_pd(r02, r13);
  const __m256d n2 = _mm256_unpacklo_pd(s02, s13), n3 = _mm256_unpackhi_pd(s02, s13);
  __m256d sum = _mm256_add_pd(_mm256_mul_pd(w0, n0), _mm256_mul_pd(w1, n1));
  sum = _mm256_add_pd(sum, _mm256_mul_pd(w2, n2));
  return _mm256_add_pd(sum, _mm256_mul_pd(w3, n3));
}
#endif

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

std::size_t ParcelPush::ChunkBands::Open(std::size_t chunk, const double* py, std::size_t k0,
                                         std::size_t k1, const LatticeAxis& row_axis,
                                         std::size_t stride, int fields) {
  int lo = 0, hi = -1;
  RowsTouched(py, k0, k1, row_axis, lo, hi);
  Chunk& c = chunks[chunk];
  c.row0 = lo;
  c.band = static_cast<std::size_t>(hi >= lo ? hi - lo + 1 : 0) * stride;
  c.values.assign(static_cast<std::size_t>(fields) * c.band, 0.0);
  return static_cast<std::size_t>(lo) * stride;
}

void ParcelPush::ChunkBands::AddTo(double* const* fields, int count, std::size_t stride) const {
  for (const Chunk& c : chunks) {
    const std::size_t shift = static_cast<std::size_t>(c.row0) * stride;
    for (int q = 0; q < count; ++q) {
      double* dst = fields[q] + shift;
      const double* src = c.values.data() + q * c.band;
      for (std::size_t i = 0; i < c.band; ++i) dst[i] += src[i];
    }
  }
}

void ParcelPush::Move(Parcels& P, const GasFields& f, double dt, std::uint64_t step,
                      double time_s) {
  ComputePressureGradient(f);
  const std::size_t n = P.size();

  const double width = grid_.width_m;
  const double height = grid_.height_m;
  const bool periodic = cfg_.boundary == ParcelBoundary::kPeriodic;
  const double inv_rho_s = cfg_.buoyancy ? 1.0 / cfg_.rho_s : 0.0;
  const double m = particle_mass_;
  const double inv_m = 1.0 / m;
  const double inv_dt = 1.0 / dt;
  const double min_h = cfg_.drag_corrector_min_h;
  const double inv_dy_rows = static_cast<double>(grid_.ny) / height;  // rebound rows
  const double max_row = static_cast<double>(grid_.ny - 1);
  const bool exponential = cfg_.integration == DragIntegration::kExponential;
  const DennisSpinStep spin_step = MakeSpinStep(spin_, dt);
  const double gravity_net =
      cfg_.gravity * (cfg_.implied_hydrostatic_buoyancy ? 1.0 - cfg_.rho_g / cfg_.rho_s : 1.0);
  // Reverse Eq. (27) of the drag (Eq. 10): the step-averaged drag J / dt of each real particle,
  // times the particles in the parcel, per cell volume, at the start-of-step position where the
  // gas was sampled; and the drag coefficient K likewise.
  const bool deposit = cfg_.two_way_coupling && dt > 0.0;
  const double j_scale = deposit ? cfg_.real_per_parcel / (cell_volume_ * dt) : 0.0;
  const double k_scale = cfg_.real_per_parcel / cell_volume_;
  const double* ug_faces = f.u.data();
  const double* vg_faces = f.v.data();
  const double* eps_cells = f.eps_g.data();
  const double* dpdx = dpdx_.data();
  const double* dpdy = dpdy_.data();
  double* px = P.x.data();
  double* py = P.y.data();
  double* pu = P.u.data();
  double* pv = P.v.data();
  double* pw = P.omega.data();
  std::uint64_t impacts = 0;
  std::uint64_t bad = 0;

  const std::size_t chunks = (n + kDepositChunk - 1) / kDepositChunk;
  drag_bands_.chunks.resize(chunks);
  chunk_jx_.assign(chunks, 0.0);
  chunk_jy_.assign(chunks, 0.0);
  chunk_wall_.resize(chunks);
  for (auto& wc : chunk_wall_) wc.clear();
  const std::size_t stride = lat_c_.stride;
  const std::ptrdiff_t nc = static_cast<std::ptrdiff_t>(chunks);

  // Chunks of kDepositChunk parcels (threads take whole chunks); in a chunk, blocks of kDragBlock
  // parcels: (a) the Eq. (27) gathers of each parcel, (b) the drag law for the whole block with
  // vectorised log/exp (drag_difelice.h), (c) each parcel's step, spin and walls, and the drag
  // scattered into the chunk's band of cell rows, in parcel order (DepositDrag adds the bands up
  // in chunk order). A parcel's motion depends on its own data only, never
  // on its block, chunk or thread.
#pragma omp parallel for schedule(dynamic, 1) reduction(+ : impacts, bad) if (n > 2 * kDepositChunk)
  for (std::ptrdiff_t c = 0; c < nc; ++c) {
    const std::size_t c0 = static_cast<std::size_t>(c) * kDepositChunk;
    const std::size_t c1 = std::min(n, c0 + kDepositChunk);
    double* band[3] = {nullptr, nullptr, nullptr};
    std::size_t shift = 0;
    if (deposit) {
      const std::size_t chunk = static_cast<std::size_t>(c);
      shift = drag_bands_.Open(chunk, py, c0, c1, lat_c_.y, stride, 3);
      for (int q = 0; q < 3; ++q) band[q] = drag_bands_.Field(chunk, q);
    }
    double sum_jx = 0, sum_jy = 0;
    for (std::size_t first = c0; first < c1; first += kDragBlock) {
      const int nb = static_cast<int>(std::min<std::size_t>(kDragBlock, c1 - first));
      // The block arrays are 32-byte aligned: the AVX2 packets of (a0) store whole vectors.
      alignas(32) double b_ug[kDragBlock], b_vg[kDragBlock], b_ax[kDragBlock], b_ay[kDragBlock];
      alignas(32) double b_eps[kDragBlock], b_slip_sq[kDragBlock], b_k[kDragBlock];
      // The cell stencil of each parcel for the scatter in (c2): from (a0) its first node and
      // weights, from (a) the whole stencil.
      alignas(32) int a_ok[kDragBlock], a_c0[kDragBlock];
      alignas(32) double a_cw0[kDragBlock], a_cw1[kDragBlock], a_cw2[kDragBlock], a_cw3[kDragBlock];
      Stencil b_sc[kDragBlock];
      // (a0) Eq. (27) in packets for the parcels inside the interior nodes of all four axes (the
      // common case): there every edge rule gives InteriorWeights' nodes k, k + 1 and weights
      // 1 - f, f, and the four stencils are StencilOf's, so the same operations in the same order
      // as (a) give the same bits. Parcels outside are clamped to node 0 here (their values are
      // not used) and done in (a).
      if (packet_gathers_) {
        const double ux_inv = lat_u_.x.inv_h, ux_off = lat_u_.x.offset;
        const double uy_inv = lat_u_.y.inv_h, uy_off = lat_u_.y.offset;
        const double vx_inv = lat_v_.x.inv_h, vx_off = lat_v_.x.offset;
        const double vy_inv = lat_v_.y.inv_h, vy_off = lat_v_.y.offset;
        const double ux_last = lat_u_.x.n - 1, uy_last = lat_u_.y.n - 1;
        const double vx_last = lat_v_.x.n - 1, vy_last = lat_v_.y.n - 1;
        const int su_row = static_cast<int>(lat_u_.stride);
        const int sv_row = static_cast<int>(lat_v_.stride);
        const int sc_row = static_cast<int>(stride);
        const double eps_min = eps_g_min_;
#if defined(__AVX2__)
        // Four parcels per pass, in explicit AVX2: the same operations lane by lane as the loop
        // in the #else branch, but each stencil's node pairs read by 16-byte loads
        // (GatherInterior4). The last pass of a short block reads padded copies of x, y, u, v and
        // writes the spare slots of the block arrays, which nothing reads.
        const __m256d zero = _mm256_setzero_pd(), one = _mm256_set1_pd(1.0);
        const __m256d neg = _mm256_set1_pd(-0.0);
        for (int q = 0; q < nb; q += 4) {
          const std::size_t k = first + q;
          alignas(32) double pad[4][4];
          const double* in[4] = {px + k, py + k, pu + k, pv + k};
          if (q + 4 > nb) {
            for (int a = 0; a < 4; ++a) {
              for (int l = 0; l < 4; ++l) pad[a][l] = q + l < nb ? in[a][l] : 0.0;
              in[a] = pad[a];
            }
          }
          const __m256d x = _mm256_loadu_pd(in[0]);
          const __m256d y = _mm256_loadu_pd(in[1]);
          const auto units = [](__m256d s, double inv, double off) {  // NodeUnits
            return _mm256_sub_pd(_mm256_mul_pd(s, _mm256_set1_pd(inv)), _mm256_set1_pd(off));
          };
          __m256d tux = units(x, ux_inv, ux_off), tuy = units(y, uy_inv, uy_off);
          __m256d tvx = units(x, vx_inv, vx_off), tvy = units(y, vy_inv, vy_off);
          const auto inside = [zero](__m256d t, double last) {
            return _mm256_and_pd(_mm256_cmp_pd(t, zero, _CMP_GE_OQ),
                                 _mm256_cmp_pd(t, _mm256_set1_pd(last), _CMP_LT_OQ));
          };
          const __m256d ok =
              _mm256_and_pd(_mm256_and_pd(inside(tux, ux_last), inside(tuy, uy_last)),
                            _mm256_and_pd(inside(tvx, vx_last), inside(tvy, vy_last)));
          tux = _mm256_and_pd(ok, tux);  // ok ? t : +0.0
          tuy = _mm256_and_pd(ok, tuy);
          tvx = _mm256_and_pd(ok, tvx);
          tvy = _mm256_and_pd(ok, tvy);
          const __m128i kux = _mm256_cvttpd_epi32(tux), kuy = _mm256_cvttpd_epi32(tuy);
          const __m128i kvx = _mm256_cvttpd_epi32(tvx), kvy = _mm256_cvttpd_epi32(tvy);
          const __m256d fux = _mm256_sub_pd(tux, _mm256_cvtepi32_pd(kux));
          const __m256d fuy = _mm256_sub_pd(tuy, _mm256_cvtepi32_pd(kuy));
          const __m256d fvx = _mm256_sub_pd(tvx, _mm256_cvtepi32_pd(kvx));
          const __m256d fvy = _mm256_sub_pd(tvy, _mm256_cvtepi32_pd(kvy));
          const __m256d gux = _mm256_sub_pd(one, fux), guy = _mm256_sub_pd(one, fuy);
          const __m256d gvx = _mm256_sub_pd(one, fvx), gvy = _mm256_sub_pd(one, fvy);
          const auto first_node = [](__m128i ky, int row, __m128i kx) {
            return _mm_add_epi32(_mm_mullo_epi32(ky, _mm_set1_epi32(row)), kx);
          };
          alignas(16) int iu[4], iv[4];
          _mm_store_si128(reinterpret_cast<__m128i*>(iu), first_node(kuy, su_row, kux));
          _mm_store_si128(reinterpret_cast<__m128i*>(iv), first_node(kvy, sv_row, kvx));
          _mm_store_si128(reinterpret_cast<__m128i*>(a_c0 + q), first_node(kuy, sc_row, kvx));
          // x-faces: x nodes of u, y nodes of u (u, dp/dx).
          const __m256d su0 = _mm256_mul_pd(gux, guy), su1 = _mm256_mul_pd(fux, guy);
          const __m256d su2 = _mm256_mul_pd(gux, fuy), su3 = _mm256_mul_pd(fux, fuy);
          const __m256d ug = GatherInterior4(ug_faces, iu, su_row, su0, su1, su2, su3);
          const __m256d gx = GatherInterior4(dpdx, iu, su_row, su0, su1, su2, su3);
          // y-faces: x nodes of v, y nodes of v (v, dp/dy: the same stencil).
          const __m256d sv0 = _mm256_mul_pd(gvx, gvy), sv1 = _mm256_mul_pd(fvx, gvy);
          const __m256d sv2 = _mm256_mul_pd(gvx, fvy), sv3 = _mm256_mul_pd(fvx, fvy);
          const __m256d vg = GatherInterior4(vg_faces, iv, sv_row, sv0, sv1, sv2, sv3);
          const __m256d gy = GatherInterior4(dpdy, iv, sv_row, sv0, sv1, sv2, sv3);
          // Cells: x nodes of v, y nodes of u (eps_g; the drag scatter in (c2)).
          const __m256d sc0 = _mm256_mul_pd(gvx, guy), sc1 = _mm256_mul_pd(fvx, guy);
          const __m256d sc2 = _mm256_mul_pd(gvx, fuy), sc3 = _mm256_mul_pd(fvx, fuy);
          const __m256d eps_raw = GatherInterior4(eps_cells, a_c0 + q, sc_row, sc0, sc1, sc2, sc3);
          const int ok_bits = _mm256_movemask_pd(ok);
          for (int l = 0; l < 4; ++l) a_ok[q + l] = (ok_bits >> l) & 1;
          _mm256_store_pd(a_cw0 + q, sc0);
          _mm256_store_pd(a_cw1 + q, sc1);
          _mm256_store_pd(a_cw2 + q, sc2);
          _mm256_store_pd(a_cw3 + q, sc3);
          _mm256_store_pd(b_ug + q, ug);
          _mm256_store_pd(b_vg + q, vg);
          const __m256d inv_rho = _mm256_set1_pd(inv_rho_s);
          _mm256_store_pd(b_ax + q, _mm256_mul_pd(_mm256_xor_pd(gx, neg), inv_rho));
          _mm256_store_pd(b_ay + q, _mm256_sub_pd(_mm256_mul_pd(_mm256_xor_pd(gy, neg), inv_rho),
                                                  _mm256_set1_pd(gravity_net)));
          // eps_raw < eps_min ? eps_min : (eps_raw > 1 ? 1 : eps_raw); a NaN stays a NaN.
          const __m256d e_min = _mm256_set1_pd(eps_min);
          const __m256d capped =
              _mm256_blendv_pd(eps_raw, one, _mm256_cmp_pd(eps_raw, one, _CMP_GT_OQ));
          _mm256_store_pd(b_eps + q, _mm256_blendv_pd(capped, e_min,
                                                      _mm256_cmp_pd(eps_raw, e_min, _CMP_LT_OQ)));
          const __m256d wx = _mm256_sub_pd(ug, _mm256_loadu_pd(in[2]));
          const __m256d wy = _mm256_sub_pd(vg, _mm256_loadu_pd(in[3]));
          _mm256_store_pd(b_slip_sq + q,
                          _mm256_add_pd(_mm256_mul_pd(wx, wx), _mm256_mul_pd(wy, wy)));
        }
#else
#pragma omp simd
        for (int q = 0; q < nb; ++q) {
          const std::size_t k = first + q;
          const double x = px[k];
          const double y = py[k];
          double tux = x * ux_inv - ux_off, tuy = y * uy_inv - uy_off;  // NodeUnits
          double tvx = x * vx_inv - vx_off, tvy = y * vy_inv - vy_off;
          // & rather than &&: no branches, so the loop vectorises.
          const bool ok = (tux >= 0.0) & (tux < ux_last) & (tuy >= 0.0) & (tuy < uy_last) &
                          (tvx >= 0.0) & (tvx < vx_last) & (tvy >= 0.0) & (tvy < vy_last);
          tux = ok ? tux : 0.0;
          tuy = ok ? tuy : 0.0;
          tvx = ok ? tvx : 0.0;
          tvy = ok ? tvy : 0.0;
          const int kux = static_cast<int>(tux), kuy = static_cast<int>(tuy);
          const int kvx = static_cast<int>(tvx), kvy = static_cast<int>(tvy);
          const double fux = tux - kux, fuy = tuy - kuy, fvx = tvx - kvx, fvy = tvy - kvy;
          const double gux = 1.0 - fux, guy = 1.0 - fuy, gvx = 1.0 - fvx, gvy = 1.0 - fvy;
          // x-faces: x nodes of u, y nodes of u (u, dp/dx).
          const int iu = kuy * su_row + kux;
          const double su0 = gux * guy, su1 = fux * guy, su2 = gux * fuy, su3 = fux * fuy;
          const double ug = GatherInterior(ug_faces, iu, su_row, su0, su1, su2, su3);
          const double gx = GatherInterior(dpdx, iu, su_row, su0, su1, su2, su3);
          // y-faces: x nodes of v, y nodes of v (v, dp/dy: the same stencil).
          const int iv = kvy * sv_row + kvx;
          const double sv0 = gvx * gvy, sv1 = fvx * gvy, sv2 = gvx * fvy, sv3 = fvx * fvy;
          const double vg = GatherInterior(vg_faces, iv, sv_row, sv0, sv1, sv2, sv3);
          const double gy = GatherInterior(dpdy, iv, sv_row, sv0, sv1, sv2, sv3);
          // Cells: x nodes of v, y nodes of u (eps_g; the drag scatter in (c2)).
          const int ic = kuy * sc_row + kvx;
          const double sc0 = gvx * guy, sc1 = fvx * guy, sc2 = gvx * fuy, sc3 = fvx * fuy;
          const double eps_raw = GatherInterior(eps_cells, ic, sc_row, sc0, sc1, sc2, sc3);
          a_ok[q] = ok ? 1 : 0;
          a_c0[q] = ic;
          a_cw0[q] = sc0;
          a_cw1[q] = sc1;
          a_cw2[q] = sc2;
          a_cw3[q] = sc3;
          b_ug[q] = ug;
          b_vg[q] = vg;
          b_ax[q] = -gx * inv_rho_s;
          b_ay[q] = -gy * inv_rho_s - gravity_net;
          b_eps[q] = eps_raw < eps_min ? eps_min : (eps_raw > 1.0 ? 1.0 : eps_raw);
          const double wx = ug - pu[k], wy = vg - pv[k];
          b_slip_sq[q] = wx * wx + wy * wy;
        }
#endif
      } else {
        for (int q = 0; q < nb; ++q) a_ok[q] = 0;
      }
      // (a) The parcels (a0) left, one by one.
      for (int q = 0; q < nb; ++q) {
        if (a_ok[q]) continue;
        const std::size_t k = first + q;
        const double x = px[k];
        const double y = py[k];
        // Eq. (27) stencils: u and dp/dx on the x-faces, v on the y-faces, dp/dy on the y-faces
        // (extrapolated at the walls), eps_g on the cell centres. The lattices share nodes axis by
        // axis (constructor), so away from the edges one axis evaluation serves several of them.
        AxisWeights xu = WeightsOnAxis(x, lat_u_.x), xv, xg, xc;
        const bool x_inside = InteriorWeights(NodeUnits(x, lat_v_.x), lat_v_.x.n, xv);
        if (x_inside) {
          xg = xv;
          xc = xv;
        } else {
          xv = WeightsOnAxis(x, lat_v_.x);
          xg = WeightsOnAxis(x, lat_gy_.x);
          xc = WeightsOnAxis(x, lat_c_.x);
        }
        const AxisWeights yv = WeightsOnAxis(y, lat_v_.y);  // lat_gy_.y is the same axis
        AxisWeights yu, yc;
        if (InteriorWeights(NodeUnits(y, lat_u_.y), lat_u_.y.n, yu)) {
          yc = yu;
        } else {
          yu = WeightsOnAxis(y, lat_u_.y);
          yc = WeightsOnAxis(y, lat_c_.y);
        }
        const Stencil su = StencilOf(xu, yu, lat_u_.stride);
        const Stencil sv = StencilOf(xv, yv, lat_v_.stride);
        const Stencil sg = x_inside ? sv : StencilOf(xg, yv, lat_gy_.stride);
        b_sc[q] = StencilOf(xc, yc, stride);
        const double ug = Gather(su, ug_faces);
        const double vg = Gather(sv, vg_faces);
        const double eps_raw = Gather(b_sc[q], eps_cells);
        b_ug[q] = ug;
        b_vg[q] = vg;
        // Eq. (12) per unit mass: buoyancy -grad p / rho_s and gravity.
        b_ax[q] = -Gather(su, dpdx) * inv_rho_s;
        b_ay[q] = -Gather(sg, dpdy) * inv_rho_s - gravity_net;
        b_eps[q] = eps_raw < eps_g_min_ ? eps_g_min_ : (eps_raw > 1.0 ? 1.0 : eps_raw);
        const double wx = ug - pu[k], wy = vg - pv[k];
        b_slip_sq[q] = wx * wx + wy * wy;
      }
      for (int q = nb; q < kDragBlock; ++q) b_eps[q] = 1.0, b_slip_sq[q] = 1.0;  // unused slots
      DiFeliceDragCoefficientBlock(cfg_.d_p, cfg_.rho_g, cfg_.mu_g, b_eps, b_slip_sq, b_k);
      // (c1) Eq. (12) and the spin for the whole block in packets: the series branch of the
      // exponential step (parcel_motion.h), straight-line and term by term as Translate, so the
      // same bits as one parcel at a time. Parcels outside it (h >= 1/16, or h > min_h, which
      // take the corrector) and the explicit scheme are redone one by one in (c2).
      alignas(16) double t_x[kDragBlock], t_y[kDragBlock], t_u[kDragBlock], t_v[kDragBlock];
      alignas(16) double t_jx[kDragBlock], t_jy[kDragBlock], t_w[kDragBlock];
      if (exponential) {
#pragma omp simd
        for (int q = 0; q < nb; ++q) {
          const std::size_t k = first + q;
          const double h = dt * (inv_m * b_k[q]);
          double phi1, phi2;
          ExponentialPhiSeries(h, phi1, phi2);
          const TranslationStep s = TranslateExponential(
              px[k], py[k], pu[k], pv[k], b_ug[q], b_vg[q], b_ax[q], b_ay[q], h, phi1, phi2, m, dt);
          t_x[q] = s.x;
          t_y[q] = s.y;
          t_u[q] = s.u;
          t_v[q] = s.v;
          t_jx[q] = s.jx;
          t_jy[q] = s.jy;
        }
      }
      if (cfg_.rotation) {
#pragma omp simd
        for (int q = 0; q < nb; ++q) t_w[q] = SpinAfter(pw[first + q], spin_step);
      } else {
        for (int q = 0; q < nb; ++q) t_w[q] = pw[first + q];
      }
      // (c2) per parcel: the parcels (c1) left, the walls, the state and the deposit.
      for (int q = 0; q < nb; ++q) {
        const std::size_t k = first + q;
        double inv_tau = inv_m * b_k[q];
        const double h = dt * inv_tau;
        TranslationStep s;
        if (exponential && h < kExponentialSeriesMaxH && !(h > min_h)) {
          s = {t_x[q], t_y[q], t_u[q], t_v[q], t_jx[q], t_jy[q]};
        } else {
          const double x = px[k];
          const double y = py[k];
          const double u = pu[k];
          const double v = pv[k];
          const double ug = b_ug[q], vg = b_vg[q], ax = b_ax[q], ay = b_ay[q];
          s = Translate(x, y, u, v, ug, vg, ax, ay, inv_tau, m, dt, cfg_.integration);
          if (exponential && h > min_h) {
            // Picard corrector: K at the step-averaged slip of the previous pass (scalar law, in
            // double throughout).
            const double log_eps = std::log(b_eps[q]);
            for (int pass = 0; pass < cfg_.drag_corrector_passes; ++pass) {
              const double bx = ug - (s.x - x) * inv_dt, by = vg - (s.y - y) * inv_dt;
              inv_tau = inv_m * DiFeliceDragCoefficient(cfg_.d_p, cfg_.rho_g, cfg_.mu_g, b_eps[q],
                                                        log_eps, std::sqrt(bx * bx + by * by));
              s = Translate(x, y, u, v, ug, vg, ax, ay, inv_tau, m, dt, cfg_.integration);
            }
          }
        }

        double w = t_w[q];
        if (periodic) {
          s.x = WrapPeriodic(s.x, width);
          s.y = WrapPeriodic(s.y, height);
        } else {
          const double v_before = s.v;
          const int hits = ReflectAtSideWalls(s.x, s.u, s.v, width, cfg_.wall);
          if (hits > 0) {
            w = 0.0;  // Sec. 3.6: spin set to zero at the wall
            const double row = std::floor(s.y * inv_dy_rows);
            const auto j = static_cast<std::uint32_t>(std::clamp(row, 0.0, max_row));
            chunk_wall_[static_cast<std::size_t>(c)].emplace_back(j, v_before - s.v);
          }
          impacts += static_cast<std::uint64_t>(hits);
        }
        // One test for the five components: a NaN or infinity in any makes the sum non-finite
        // (it also flags a state whose components reach 1e308, which has diverged too).
        if (!std::isfinite(s.x + s.y + s.u + s.v + w)) ++bad;
        px[k] = s.x;
        py[k] = s.y;
        pu[k] = s.u;
        pv[k] = s.v;
        pw[k] = w;
        sum_jx += s.jx;
        sum_jy += s.jy;
        if (deposit) {
          const double values[3] = {s.jx * j_scale, s.jy * j_scale, inv_tau * m * k_scale};
          if (a_ok[q]) {
            const std::size_t i0 = static_cast<std::size_t>(a_c0[q]) - shift;
            for (int b = 0; b < 3; ++b) {
              ScatterInterior(band[b], i0, stride, a_cw0[q], a_cw1[q], a_cw2[q], a_cw3[q],
                              values[b]);
            }
          } else {
            Stencil sc = b_sc[q];
            for (std::size_t& i : sc.idx) i -= shift;
            for (int b = 0; b < 3; ++b) Scatter(sc, values[b], band[b]);
          }
        }
      }
    }
    chunk_jx_[static_cast<std::size_t>(c)] = sum_jx;
    chunk_jy_[static_cast<std::size_t>(c)] = sum_jy;
  }
  drag_deposited_ = deposit;
  state_.counters.wall_impacts += impacts;
  if (!periodic) {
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
  for (std::size_t c = 0; c < chunks; ++c) {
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
  // Real particles per cell by reverse Eq. (27), in fixed chunks of parcels, each into its band of
  // cell rows in parcel order, the bands added up in chunk order (see Move and ChunkBands).
  const std::size_t n = P.size();
  const double weight = cfg_.real_per_parcel;
  const double* px = P.x.data();
  const double* py = P.y.data();
  const std::size_t stride = lat_c_.stride;
  const std::size_t chunks = (n + kDepositChunk - 1) / kDepositChunk;
  solids_bands_.chunks.resize(chunks);
  // The stencils of parcels [first, first + nb) (nb <= kDragBlock): in packets for parcels inside
  // the interior cell nodes of both axes, where StencilAt gives InteriorWeights' nodes and weights
  // (as Move's (a0), the same bits); the others by StencilAt. Indices relative to the band.
  struct BlockStencils {
    alignas(32) int ok[kDragBlock], node0[kDragBlock];
    alignas(32) double w0[kDragBlock], w1[kDragBlock], w2[kDragBlock], w3[kDragBlock];
  };
  const auto block_stencils = [&](std::size_t first, int nb, BlockStencils& bs) {
    if (packet_gathers_) {
      const double x_inv = lat_c_.x.inv_h, x_off = lat_c_.x.offset;
      const double y_inv = lat_c_.y.inv_h, y_off = lat_c_.y.offset;
      const double x_last = lat_c_.x.n - 1, y_last = lat_c_.y.n - 1;
      const int row = static_cast<int>(stride);
#pragma omp simd
      for (int q = 0; q < nb; ++q) {
        double tx = px[first + q] * x_inv - x_off, ty = py[first + q] * y_inv - y_off;
        const bool in = (tx >= 0.0) & (tx < x_last) & (ty >= 0.0) & (ty < y_last);
        tx = in ? tx : 0.0;
        ty = in ? ty : 0.0;
        const int kx = static_cast<int>(tx), ky = static_cast<int>(ty);
        const double fx = tx - kx, fy = ty - ky, gx = 1.0 - fx, gy = 1.0 - fy;
        bs.ok[q] = in ? 1 : 0;
        bs.node0[q] = ky * row + kx;
        bs.w0[q] = gx * gy;
        bs.w1[q] = fx * gy;
        bs.w2[q] = gx * fy;
        bs.w3[q] = fx * fy;
      }
    } else {
      for (int q = 0; q < nb; ++q) bs.ok[q] = 0;
    }
  };
  const auto scatter_one = [&](std::size_t k, int q, const BlockStencils& bs, std::size_t shift,
                               double* out) {
    Stencil st;
    if (bs.ok[q]) {
      const std::size_t i0 = static_cast<std::size_t>(bs.node0[q]);
      st = {{i0, i0 + 1, i0 + stride, i0 + stride + 1}, {bs.w0[q], bs.w1[q], bs.w2[q], bs.w3[q]}};
    } else {
      st = StencilAt(px[k], py[k], lat_c_);
    }
    for (std::size_t& i : st.idx) i -= shift;
    Scatter(st, weight, out);
  };
  // Chunks two at a time, their parcels' scatters alternating: each chunk still adds its own
  // parcels into its own band in parcel order (so the same sums, the same bits), but the two
  // bands' chains of read-modify-writes (successive parcels of a cell add to the same nodes, each
  // waiting for the last one's store) now overlap.
  const std::ptrdiff_t pairs = static_cast<std::ptrdiff_t>((chunks + 1) / 2);
#pragma omp parallel for schedule(dynamic, 1) if (n > 2 * kDepositChunk)
  for (std::ptrdiff_t pc = 0; pc < pairs; ++pc) {
    std::size_t c0[2], len[2] = {0, 0}, shift[2] = {0, 0};
    double* out[2] = {nullptr, nullptr};
    for (int h = 0; h < 2; ++h) {
      const std::size_t chunk = 2 * static_cast<std::size_t>(pc) + static_cast<std::size_t>(h);
      c0[h] = chunk * kDepositChunk;
      if (chunk >= chunks) continue;
      const std::size_t c1 = std::min(n, c0[h] + kDepositChunk);
      len[h] = c1 - c0[h];
      shift[h] = solids_bands_.Open(chunk, py, c0[h], c1, lat_c_.y, stride, 1);
      out[h] = solids_bands_.Field(chunk, 0);
    }
    BlockStencils bs[2];
    for (std::size_t off = 0; off < std::max(len[0], len[1]); off += kDragBlock) {
      int nb[2];
      for (int h = 0; h < 2; ++h) {
        nb[h] =
            off < len[h] ? static_cast<int>(std::min<std::size_t>(kDragBlock, len[h] - off)) : 0;
        block_stencils(c0[h] + off, nb[h], bs[h]);
      }
      const int nb_max = std::max(nb[0], nb[1]);
      for (int q = 0; q < nb_max; ++q) {
        if (q < nb[0]) scatter_one(c0[0] + off + q, q, bs[0], shift[0], out[0]);
        if (q < nb[1]) scatter_one(c0[1] + off + q, q, bs[1], shift[1], out[1]);
      }
    }
  }
  std::fill(solids_count_.begin(), solids_count_.end(), 0.0);
  double* const count[1] = {solids_count_.data()};
  solids_bands_.AddTo(count, 1, stride);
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
