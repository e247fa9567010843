#include "solver/gas_solver.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <type_traits>

#include "solver/errors.h"
#include "solver/sgs_yoshizawa.h"
#include "solver/stopwatch.h"

// Forces a lambda of the predictor inline (GCC and Clang), so that its interior loops vectorise
// instead of calling a clone per face.
#define RISER_INLINE __attribute__((always_inline))

namespace riser::solver {

namespace {

// Runs body(i, in_range) for i in [first, last): in_range = true for i in [lo, hi] (the points
// whose whole stencil lies inside the arrays, read there by plain indexing), false elsewhere (the
// boundary-aware accessors). Both give the same values, so the split changes no bit.
template <class Body>
inline void SplitRange(int first, int last, int lo, int hi, const Body& body) {
  lo = std::max(lo, first);
  hi = std::min(hi, last - 1);
  if (lo > hi) {
    for (int i = first; i < last; ++i) body(i, std::false_type{});
    return;
  }
  for (int i = first; i < lo; ++i) body(i, std::false_type{});
  for (int i = lo; i <= hi; ++i) body(i, std::true_type{});
  for (int i = hi + 1; i < last; ++i) body(i, std::false_type{});
}

// SplitRange with the in-range points as one `omp simd` loop, for bodies that write only their own
// point i (no reduction, no carried dependence). Vector lanes round each operation as the scalar
// code does (-ffp-contract=off), so the bits are those of SplitRange.
template <class Body>
inline void SplitRangeSimd(int first, int last, int lo, int hi, const Body& body) {
  lo = std::max(lo, first);
  hi = std::min(hi, last - 1);
  if (lo > hi) {
    for (int i = first; i < last; ++i) body(i, std::false_type{});
    return;
  }
  for (int i = first; i < lo; ++i) body(i, std::false_type{});
#pragma omp simd
  for (int i = lo; i <= hi; ++i) body(i, std::true_type{});
  for (int i = hi + 1; i < last; ++i) body(i, std::false_type{});
}

// k mod n in [0, n); the accessors ask for at most one period outside, which needs no division.
inline int Wrap(int k, int n) {
  if (k >= 0 && k < n) return k;
  if (k < 0 && k >= -n) return k + n;
  if (k >= n && k < 2 * n) return k - n;
  return ((k % n) + n) % n;
}

bool Periodic(const CaseParams& p, bool grid_flag) {
  return grid_flag || p.scene == Scene::kPeriodicBox;
}

// models.unguarded_stability_study lifts the step check for a stability study; the non-finite
// and velocity-bound checks after the step stay on.
GasSolverOptions WithCaseGuards(GasSolverOptions o, const CaseParams& params) {
  if (params.models.unguarded_stability_study) o.enforce_step_limits = false;
  return o;
}

}  // namespace

GasSolver::GasSolver(const CaseParams& params, GasFields& fields, GasSolverOptions options)
    : p_(params),
      f_(fields),
      opt_(WithCaseGuards(options, params)),
      nx_(fields.grid.nx),
      ny_(fields.grid.ny),
      dx_(fields.grid.dx()),
      dy_(fields.grid.dy()),
      periodic_x_(Periodic(params, fields.grid.periodic_x)),
      periodic_y_(Periodic(params, fields.grid.periodic_y)),
      delta_(LesFilterWidth(dx_, dy_)),
      c_v_(params.les_cv > 0 ? params.les_cv : kYoshizawaCv),
      c_eps_(options.les_c_eps > 0 ? options.les_c_eps : kYoshizawaCeps),
      velocity_limit_(options.velocity_limit_factor *
                      std::max(std::abs(params.superficial_velocity), 1.0)),
      parallel_rows_(fields.grid.nx * fields.grid.ny >= kParallelRowsMinCells),
      pressure_(fields.grid, periodic_x_, periodic_y_, options.pressure_method,
                options.pressure_max_iterations),
      eps_now_(fields.eps_g),
      eps_before_(fields.eps_g),
      u_star_(fields.u.size(), 0.0),
      v_star_(fields.v.size(), 0.0),
      div_u_(fields.grid.cells(), 0.0),
      tau_xx_(fields.grid.cells(), 0.0),
      tau_yy_(fields.grid.cells(), 0.0),
      tau_xy_(static_cast<std::size_t>(nx_ + 1) * (ny_ + 1), 0.0),
      damp_u_(fields.u.size(), 1.0),
      damp_v_(fields.v.size(), 1.0),
      coeff_x_(fields.grid.cells(), 0.0),
      coeff_y_(fields.grid.cells(), 0.0),
      rhs_(Eigen::VectorXd::Zero(static_cast<Eigen::Index>(fields.grid.cells()))),
      phi_(Eigen::VectorXd::Zero(static_cast<Eigen::Index>(fields.grid.cells()))),
      dphi_(Eigen::VectorXd::Zero(static_cast<Eigen::Index>(fields.grid.cells()))),
      phi_old_(fields.grid.cells(), 0.0) {
  const Grid& g = fields.grid;
  if (g.nx < 1 || g.ny < 1 || !(g.width_m > 0) || !(g.height_m > 0)) {
    throw std::invalid_argument("GasSolver: empty grid");
  }
  if ((params.nx > 0 && params.nx != g.nx) || (params.ny > 0 && params.ny != g.ny)) {
    throw std::invalid_argument("GasSolver: CaseParams nx/ny differ from the fields' grid");
  }
  if (!(params.rho_g > 0) || !(params.mu_g >= 0)) {
    throw std::invalid_argument("GasSolver: rho_g must be > 0 and mu_g >= 0");
  }
  if (fields.u.size() != static_cast<std::size_t>(g.nx + 1) * g.ny ||
      fields.p.size() != g.cells() || fields.eps_g.size() != g.cells() ||
      fields.mu_t.size() != g.cells() || fields.drag_x.size() != g.cells() ||
      fields.drag_y.size() != g.cells() || fields.drag_coeff.size() != g.cells() ||
      fields.v.size() != static_cast<std::size_t>(g.nx) * (g.ny + 1)) {
    throw std::invalid_argument("GasSolver: field sizes do not match the grid");
  }
  // The first guess of CG is the caller's pressure unless it is the untouched zero field.
  if (std::any_of(f_.p.begin(), f_.p.end(), [](double x) { return x != 0.0; })) {
    for (std::size_t c = 0; c < f_.p.size(); ++c) {
      phi_[static_cast<Eigen::Index>(c)] = f_.p[c] - GaugeOffset();
    }
  }
}

// The pressure system is solved for the gauge pressure p - p_out: with p_out ~ 1e5 Pa against
// pressure differences of 1e-3 Pa across a laminar channel, the absolute pressure would cost seven
// digits of the solve's precision.
double GasSolver::GaugeOffset() const { return periodic_y_ ? 0.0 : p_.outlet_pressure_pa; }

// ---------------------------------------------------------------------------------------------
// Ghost values. Walls: u = 0 on the wall face, v mirrored (v_ghost = -v) so that v = 0 on the
// wall to second order. Inlet: v prescribed on the face, u mirrored (u = 0 on the boundary).
// Outlet: zero-gradient u and v. Periodic: wrapped indices.

// The accessors are inline and free of recursion (the ghost rules set a sign and an index):
// Predict and the stress loops call them about twenty times per face.
inline double GasSolver::U(int i, int j) const {
  double sign = 1.0;
  if (j < 0 || j >= ny_) {
    if (periodic_y_) {
      j = Wrap(j, ny_);
    } else if (j < 0) {
      sign = -1.0;  // inlet: the mirror of the first row
      j = 0;
    } else {
      j = ny_ - 1;  // outlet: zero gradient
    }
  }
  if (i < 0 || i > nx_) {
    if (periodic_x_) {
      i = Wrap(i, nx_);
    } else {
      i = i < 0 ? 0 : nx_;
    }
  }
  const double u = f_.u[f_.u_index(i, j)];
  return sign < 0.0 ? -u : u;
}

inline double GasSolver::V(int i, int j) const {
  double sign = 1.0;
  if (i < 0 || i >= nx_) {
    if (periodic_x_) {
      i = Wrap(i, nx_);
    } else {
      sign = -1.0;  // wall: the mirror of the outermost column
      i = i < 0 ? 0 : nx_ - 1;
    }
  }
  if (j < 0 || j > ny_) {
    if (periodic_y_) {
      j = Wrap(j, ny_);
    } else {
      j = j < 0 ? 0 : ny_;
    }
  }
  const double v = f_.v[f_.v_index(i, j)];
  return sign < 0.0 ? -v : v;
}

inline double GasSolver::C(const double* a, int i, int j) const {
  i = periodic_x_ ? Wrap(i, nx_) : std::clamp(i, 0, nx_ - 1);
  j = periodic_y_ ? Wrap(j, ny_) : std::clamp(j, 0, ny_ - 1);
  return a[f_.grid.cell(i, j)];
}

inline double GasSolver::C(const std::vector<double>& a, int i, int j) const {
  return C(a.data(), i, j);
}

// ---------------------------------------------------------------------------------------------

// The predictor's two accessors of u, v and cell arrays, with the same values: GhostAccess
// through U, V and C (ghost values, wrapping, clamping) for any face, PlainAccess by plain indexing
// for faces whose whole stencil lies inside the arrays. A face computes the same operations in the
// same order with either, so its bits do not depend on which one it took; the plain one lets the
// interior rows vectorise (docs/performance.md).
struct GasSolver::GhostAccess {
  const GasSolver* s;
  RISER_INLINE double U(int i, int j) const { return s->U(i, j); }
  RISER_INLINE double V(int i, int j) const { return s->V(i, j); }
  RISER_INLINE double C(const double* a, int i, int j) const { return s->C(a, i, j); }
};

struct GasSolver::PlainAccess {
  const double* u;
  const double* v;
  std::size_t nxu, nxc;  // row lengths of u (nx + 1) and of v and the cells (nx)
  RISER_INLINE double U(int i, int j) const {
    return u[static_cast<std::size_t>(j) * nxu + static_cast<std::size_t>(i)];
  }
  RISER_INLINE double V(int i, int j) const {
    return v[static_cast<std::size_t>(j) * nxc + static_cast<std::size_t>(i)];
  }
  RISER_INLINE double C(const double* a, int i, int j) const {
    return a[static_cast<std::size_t>(j) * nxc + static_cast<std::size_t>(i)];
  }
};

namespace {

// eps_g at the cell corner (ic, jc), the mean of its four cells, through the accessor a.
template <class Access>
RISER_INLINE inline double EpsCorner(const Access& a, const double* eps, int ic, int jc) {
  return 0.25 * (a.C(eps, ic - 1, jc - 1) + a.C(eps, ic, jc - 1) + a.C(eps, ic - 1, jc) +
                 a.C(eps, ic, jc));
}

// Blended flux of the transported quantity phi (upstream value phi_a, downstream phi_b) by the
// transport velocity w at a control-volume face of void fraction e.
struct DonorCellFlux {
  double gamma;
  RISER_INLINE double operator()(double e, double w, double phi_a, double phi_b) const {
    return e * (w * 0.5 * (phi_a + phi_b) + gamma * std::abs(w) * 0.5 * (phi_a - phi_b));
  }
};

// The largest |a[k]|, at least 0, as a vectorised max reduction. Like the sequential
// std::max(m, |a[k]|) it skips NaN (a comparison with NaN is false, so no lane ever takes one),
// and the maximum of the rest is exact and does not depend on the order: the result has the bits
// of the sequential loop.
inline double MaxAbs(const double* x, std::size_t n) {
  double m = 0;
#pragma omp simd reduction(max : m)
  for (std::size_t k = 0; k < n; ++k) {
    const double a = std::abs(x[k]);
    m = a > m ? a : m;
  }
  return m;
}

inline double MaxAbs(const std::vector<double>& a) { return MaxAbs(a.data(), a.size()); }

// True when some a[k] fails keep(a[k]) (a vectorised scan; the caller then looks for it).
template <class Keep>
inline bool AnyFails(const std::vector<double>& a, const Keep& keep) {
  const double* x = a.data();
  const std::size_t n = a.size();
  int bad = 0;
#pragma omp simd reduction(| : bad)
  for (std::size_t k = 0; k < n; ++k) bad |= keep(x[k]) ? 0 : 1;
  return bad != 0;
}

}  // namespace

double GasSolver::MaxConvectiveRate() const {
  const double umax = MaxAbs(f_.u);
  double vmax = MaxAbs(f_.v);
  if (!periodic_y_) {
    double eps_min = 1.0;
    for (int i = 0; i < nx_; ++i) eps_min = std::min(eps_min, f_.eps_g[f_.grid.cell(i, 0)]);
    if (eps_min > 0) vmax = std::max(vmax, std::abs(p_.superficial_velocity) / eps_min);
  }
  return umax / dx_ + vmax / dy_;
}

double GasSolver::MaxViscousRate() const {
  // A vectorised max reduction that skips NaN like std::max: exact and order-free (see MaxAbs).
  double nu = 0;
  const double* eps = f_.eps_g.data();
  const double* mu_t = f_.mu_t.data();
  const double mu_g = p_.mu_g;
  const double rho = p_.rho_g;
  const std::size_t n = f_.eps_g.size();
  if (p_.models.les) {
#pragma omp simd reduction(max : nu)
    for (std::size_t c = 0; c < n; ++c) {
      // std::max(eps, 1e-12) written on values: std::max's select of references does not vectorise.
      const double e = eps[c];
      const double x = (mu_g + mu_t[c]) / (rho * (e < 1e-12 ? 1e-12 : e));
      nu = x > nu ? x : nu;
    }
  } else {
#pragma omp simd reduction(max : nu)
    for (std::size_t c = 0; c < n; ++c) {
      const double e = eps[c];
      const double x = (mu_g + 0.0) / (rho * (e < 1e-12 ? 1e-12 : e));
      nu = x > nu ? x : nu;
    }
  }
  return nu * (1.0 / (dx_ * dx_) + 1.0 / (dy_ * dy_));
}

double GasSolver::StableDt() const {
  double dt = std::numeric_limits<double>::infinity();
  const double conv = MaxConvectiveRate();
  const double visc = MaxViscousRate();
  if (conv > 0) dt = std::min(dt, p_.cfl / conv);
  if (visc > 0) dt = std::min(dt, p_.cfl * kViscousLimit / visc);
  if (p_.dt_max_s > 0) dt = std::min(dt, p_.dt_max_s);
  if (p_.dt_min_s > 0) dt = std::max(dt, p_.dt_min_s);
  return dt;
}

double GasSolver::CaseDt() const { return p_.adaptive_dt ? StableDt() : p_.fixed_dt_s; }

void GasSolver::ApplyInlet() {
  if (periodic_y_) return;
  for (int i = 0; i < nx_; ++i) {
    f_.v[f_.v_index(i, 0)] = p_.superficial_velocity / f_.eps_g[f_.grid.cell(i, 0)];
  }
}

void GasSolver::InitializeUniformFlow() {
  std::fill(f_.u.begin(), f_.u.end(), 0.0);
  for (int j = 0; j <= ny_; ++j) {
    for (int i = 0; i < nx_; ++i) {
      const double eps_f = 0.5 * (C(f_.eps_g, i, j - 1) + C(f_.eps_g, i, j));
      f_.v[f_.v_index(i, j)] = p_.superficial_velocity / eps_f;
    }
  }
}

void GasSolver::ResetVoidFractionReference() {
  eps_now_ = f_.eps_g;
  eps_before_ = f_.eps_g;
}

// |S|^2 = 2 (S_xx^2 + S_yy^2) + 4 S_xy^2 with S_xx, S_yy at the centre (one-sided differences of
// the face velocities, second order) and S_xy^2 the mean of its four corner values.
// eps_g on the four faces of cell (i, j), the arithmetic mean of the two cells beside each (the
// operator's eps_f, gas_pressure.h): with kInRange the neighbours are read by plain indexing (the
// caller guarantees i in [1, nx - 2] and j in [1, ny - 2]), else through C.
template <bool kInRange>
GasSolver::FaceEps GasSolver::FaceVoidFractions(const std::vector<double>& eps, int i,
                                                int j) const {
  const std::size_t c = f_.grid.cell(i, j);
  const auto nxc = static_cast<std::size_t>(nx_);
  double left, right, below, above;
  if constexpr (kInRange) {
    left = eps[c - 1];
    right = eps[c + 1];
    below = eps[c - nxc];
    above = eps[c + nxc];
  } else {
    left = C(eps, i - 1, j);
    right = C(eps, i + 1, j);
    below = C(eps, i, j - 1);
    above = C(eps, i, j + 1);
  }
  return {0.5 * (left + eps[c]), 0.5 * (eps[c] + right), 0.5 * (below + eps[c]),
          0.5 * (eps[c] + above)};
}

std::vector<double> GasSolver::StrainRateMagnitude() const {
  std::vector<double> g2((static_cast<std::size_t>(nx_) + 1) * (ny_ + 1), 0.0);
  const auto nxu = static_cast<std::size_t>(nx_ + 1);
  const auto nxc = static_cast<std::size_t>(nx_);
  const double* uu = f_.u.data();
  const double* vv = f_.v.data();
  // Corners (i, j) with i in [1, nx - 1] and j in [1, ny - 1] have their four velocities in range.
#pragma omp parallel for schedule(static) if (parallel_rows_)
  for (int j = 0; j <= ny_; ++j) {
    const bool row_in = j >= 1 && j <= ny_ - 1;
    SplitRangeSimd(0, nx_ + 1, 1, row_in ? nx_ - 1 : -1, [&](int i, auto in_range) RISER_INLINE {
      double g;
      if constexpr (decltype(in_range)::value) {
        const std::size_t c = static_cast<std::size_t>(j) * nxu + static_cast<std::size_t>(i);
        const std::size_t cv = static_cast<std::size_t>(j) * nxc + static_cast<std::size_t>(i);
        g = (uu[c] - uu[c - nxu]) / dy_ + (vv[cv] - vv[cv - 1]) / dx_;
      } else {
        g = (U(i, j) - U(i, j - 1)) / dy_ + (V(i, j) - V(i - 1, j)) / dx_;
      }
      g2[static_cast<std::size_t>(j) * nxu + i] = g * g;
    });
  }
  std::vector<double> s(f_.grid.cells(), 0.0);
  // Every cell's faces are in range.
#pragma omp parallel for schedule(static) if (parallel_rows_)
  for (int j = 0; j < ny_; ++j) {
    const double* ur = uu + static_cast<std::size_t>(j) * nxu;
    const double* vr = vv + static_cast<std::size_t>(j) * nxc;
    const double* g0 = g2.data() + static_cast<std::size_t>(j) * nxu;
    const double* g1 = g0 + nxu;
    double* sr = s.data() + static_cast<std::size_t>(j) * nxc;
#pragma omp simd
    for (int i = 0; i < nx_; ++i) {
      const double sxx = (ur[i + 1] - ur[i]) / dx_;
      const double syy = (vr[i + nxc] - vr[i]) / dy_;
      const double gxy2 = 0.25 * (g0[i] + g0[i + 1] + g1[i] + g1[i + 1]);
      sr[i] = std::sqrt(2.0 * (sxx * sxx + syy * syy) + gxy2);
    }
  }
  return s;
}

void GasSolver::UpdateEddyViscosity() {
  if (!p_.models.les) {
    std::fill(f_.mu_t.begin(), f_.mu_t.end(), 0.0);
    return;
  }
  const std::vector<double> s = StrainRateMagnitude();
  const std::ptrdiff_t cells = static_cast<std::ptrdiff_t>(s.size());
#pragma omp parallel for schedule(static) if (parallel_rows_)
  for (std::ptrdiff_t c = 0; c < cells; ++c) {
    const auto k = static_cast<std::size_t>(c);
    f_.mu_t[k] = YoshizawaEddyViscosity(p_.rho_g, delta_, s[k], c_v_, c_eps_);
  }
}

// Eq. (8) with mu_g = mu_lam + mu_t (Eq. 9): normal stresses at cell centres, shear stress at the
// cell corners where du/dy and dv/dx are both central differences (standard MAC placement).
void GasSolver::ComputeStresses() {
  auto mu = [&](int i, int j) { return p_.mu_g + (p_.models.les ? C(f_.mu_t, i, j) : 0.0); };
  const auto nxu = static_cast<std::size_t>(nx_ + 1);
  const auto nxc = static_cast<std::size_t>(nx_);
  const double* uu = f_.u.data();
  const double* vv = f_.v.data();
  const double* mt = f_.mu_t.data();
  const bool les = p_.models.les;
  const double mu_g = p_.mu_g;
  // Every cell's faces and its own mu_t are in range: plain indexing, the same operations as
  // U, V and mu.
#pragma omp parallel for schedule(static) if (parallel_rows_)
  for (int j = 0; j < ny_; ++j) {
    const double* ur = uu + static_cast<std::size_t>(j) * nxu;
    const double* vr = vv + static_cast<std::size_t>(j) * nxc;
    const std::size_t row = static_cast<std::size_t>(j) * nxc;
#pragma omp simd
    for (int i = 0; i < nx_; ++i) {
      const std::size_t c = row + static_cast<std::size_t>(i);
      const double dudx = (ur[i + 1] - ur[i]) / dx_;
      const double dvdy = (vr[i + nxc] - vr[i]) / dy_;
      const double div = dudx + dvdy;
      const double m = mu_g + (les ? mt[c] : 0.0);
      div_u_[c] = div;
      tau_xx_[c] = 2.0 * m * dudx - (2.0 / 3.0) * m * div;
      tau_yy_[c] = 2.0 * m * dvdy - (2.0 / 3.0) * m * div;
    }
  }
  // Corners (i, j) with i in [1, nx - 1] and j in [1, ny - 1] have their four cells and four
  // velocities in range.
#pragma omp parallel for schedule(static) if (parallel_rows_)
  for (int j = 0; j <= ny_; ++j) {
    const bool row_in = j >= 1 && j <= ny_ - 1;
    SplitRangeSimd(0, nx_ + 1, 1, row_in ? nx_ - 1 : -1, [&](int i, auto in_range) RISER_INLINE {
      double m, g;
      if constexpr (decltype(in_range)::value) {
        const std::size_t cc = static_cast<std::size_t>(j) * nxc + static_cast<std::size_t>(i);
        // mu_t is all zeros without LES (UpdateEddyViscosity), so mu_g + mt[k] has the bits of
        // mu_g + 0.0 there, and the loop needs no select on `les`.
        const auto mu_in = [&](std::size_t k) { return mu_g + mt[k]; };
        m = 0.25 * (mu_in(cc - nxc - 1) + mu_in(cc - nxc) + mu_in(cc - 1) + mu_in(cc));
        const std::size_t c = static_cast<std::size_t>(j) * nxu + static_cast<std::size_t>(i);
        g = (uu[c] - uu[c - nxu]) / dy_ + (vv[cc] - vv[cc - 1]) / dx_;
      } else {
        m = 0.25 * (mu(i - 1, j - 1) + mu(i, j - 1) + mu(i - 1, j) + mu(i, j));
        g = (U(i, j) - U(i, j - 1)) / dy_ + (V(i, j) - V(i - 1, j)) / dx_;
      }
      tau_xy_[static_cast<std::size_t>(j) * nxu + i] = m * g;
    });
  }
}

// The point-implicit drag factor d_f = 1 / (1 + dt beta_f / (eps_f rho_g)) of every velocity face
// (beta_f, eps_f the means of the two cells beside it; 1 without implicit drag), and the pressure
// operator's face coefficients k_f = eps_f d_f (gas_pressure.h). The predictor and the projection
// both scale their increments by d_f, so the whole step solves
//   (1 + dt beta_f / (eps_f rho)) (u^{n+1} - u^n) / dt = R^n - S^n / (eps_f rho) - grad p^{n+1} /
//   rho,
// and a steady state (u^{n+1} = u^n) is R - S / (eps_f rho) = grad p / rho for any dt: the gas
// feels the full deposited drag S (docs/gas.md, "Interphase drag").
void GasSolver::UpdateDragDamping(double dt) {
  const bool implicit = p_.models.two_way_coupling && opt_.implicit_drag;
  const double rho = p_.rho_g;
  const std::vector<double>& eps = f_.eps_g;
  const std::vector<double>& beta = f_.drag_coeff;
  const auto nxu = static_cast<std::size_t>(nx_ + 1);
  const auto nxc = static_cast<std::size_t>(nx_);
  if (implicit) {
    const double* e = eps.data();
    const double* b = beta.data();
    // u-face (i, j) between cells (i - 1, j) and (i, j): both in range for i in [1, nx - 1].
    for (int j = 0; j < ny_; ++j) {
      const std::size_t row = static_cast<std::size_t>(j) * nxc;
      double* out = damp_u_.data() + static_cast<std::size_t>(j) * nxu;
      SplitRangeSimd(0, nx_ + 1, 1, nx_ - 1, [&](int i, auto in_range) RISER_INLINE {
        double el, er, bl, br;
        if constexpr (decltype(in_range)::value) {
          const std::size_t c = row + static_cast<std::size_t>(i);
          el = e[c - 1];
          er = e[c];
          bl = b[c - 1];
          br = b[c];
        } else {
          el = C(e, i - 1, j);
          er = C(e, i, j);
          bl = C(b, i - 1, j);
          br = C(b, i, j);
        }
        const double eps_f = 0.5 * (el + er);
        out[i] = 1.0 / (1.0 + dt * 0.5 * (bl + br) / (eps_f * rho));
      });
    }
    // v-face (i, j) between cells (i, j - 1) and (i, j): both in range for j in [1, ny - 1].
    for (int j = 0; j <= ny_; ++j) {
      double* out = damp_v_.data() + static_cast<std::size_t>(j) * nxc;
      const bool row_in = j >= 1 && j <= ny_ - 1;
      const std::size_t row = static_cast<std::size_t>(j) * nxc;
      SplitRangeSimd(0, nx_, 0, row_in ? nx_ - 1 : -1, [&](int i, auto in_range) RISER_INLINE {
        double eb, et, bb, bt;
        if constexpr (decltype(in_range)::value) {
          const std::size_t c = row + static_cast<std::size_t>(i);
          eb = e[c - nxc];
          et = e[c];
          bb = b[c - nxc];
          bt = b[c];
        } else {
          eb = C(e, i, j - 1);
          et = C(e, i, j);
          bb = C(b, i, j - 1);
          bt = C(b, i, j);
        }
        const double eps_f = 0.5 * (eb + et);
        out[i] = 1.0 / (1.0 + dt * 0.5 * (bb + bt) / (eps_f * rho));
      });
    }
  }
  // k_f = eps_f, times d_f for partial elimination: the x-face right of cell (i, j) is u-face
  // i + 1 (periodic: the last is u-face nx = 0), the y-face above it v-face j + 1 (the outlet face
  // at the top, or v-face ny = 0 when periodic).
  pressure_.VoidFractionFaceCoefficients(eps, coeff_x_, coeff_y_);
  if (!implicit || opt_.incremental_pressure) return;
  for (int j = 0; j < ny_; ++j) {
    const int jv = j + 1 == ny_ && periodic_y_ ? 0 : j + 1;
    double* cx = coeff_x_.data() + static_cast<std::size_t>(j) * nxc;
    double* cy = coeff_y_.data() + static_cast<std::size_t>(j) * nxc;
    const double* du = damp_u_.data() + static_cast<std::size_t>(j) * nxu;
    const double* dv = damp_v_.data() + static_cast<std::size_t>(jv) * nxc;
    const int last = periodic_x_ ? nx_ - 1 : nx_;  // periodic: the last cell's right face is 0
#pragma omp simd
    for (int i = 0; i < last; ++i) cx[i] *= du[i + 1];
    if (periodic_x_) cx[nx_ - 1] *= du[0];
#pragma omp simd
    for (int i = 0; i < nx_; ++i) cy[i] *= dv[i];
  }
}

// Explicit (forward Euler) predictor of Eq. (7) divided by eps_g rho_g at each face:
//   du/dt = -[div(eps u u) - u div(eps u)] / eps - grad p / rho_g + (div tau - S_p-g) / (eps rho_g)
//   + g
// (u times the continuity equation subtracted from Eq. 7; the pressure is left to the projection).
// The convective fluxes eps u u are those of Eq. (7) in conservation form, on the faces of each
// velocity's control volume (eps at cell centres and corners), so that the sum of eps rho times
// this term over the domain telescopes to the boundary momentum flux up to the O(h^2) residual of
// the continuity term. Each flux is the Hirt/Griebel donor-cell blend (central for gamma = 0,
// upwind for gamma = 1); with gamma = the Courant number the upwind part cancels forward Euler's
// anti-diffusion u^2 dt / 2, which keeps the scheme stable (Griebel et al. 1998, Sec. 3.2), and it
// vanishes as dt -> 0.
void GasSolver::Predict(double dt, double gamma) {
  PredictU(dt, gamma);
  PredictV(dt, gamma);
}

// x-momentum on the u faces; face (i, j) sits between cells (i-1, j) and (i, j).
void GasSolver::PredictU(double dt, double gamma) {
  const bool drag = p_.models.two_way_coupling;
  const bool incremental = opt_.incremental_pressure;
  if (drag) {
    incremental ? PredictUWith<true, true>(dt, gamma) : PredictUWith<true, false>(dt, gamma);
  } else {
    incremental ? PredictUWith<false, true>(dt, gamma) : PredictUWith<false, false>(dt, gamma);
  }
}

template <bool kDrag, bool kIncremental>
void GasSolver::PredictUWith(double dt, double gamma) {
  const double rho = p_.rho_g;
  constexpr bool drag = kDrag;
  // Raw pointers and local copies of the members: the interior loop is an `omp simd` loop, and
  // nothing it reads may look to the compiler as if the store to u* could change it.
  const double dx = dx_;
  const double dy = dy_;
  const double* eps = f_.eps_g.data();
  const double* tau_xx = tau_xx_.data();
  const double* tau_xy_p = tau_xy_.data();
  const double* drag_x = f_.drag_x.data();
  const auto nxu = static_cast<std::size_t>(nx_ + 1);
  const double* damp_u = damp_u_.data();
  // Incremental projection: the predictor carries the pressure gradient of the last step.
  constexpr bool incremental = kIncremental;
  const double* p_old = phi_old_.data();
  auto tau_xy = [=](int i, int j)
                    RISER_INLINE { return tau_xy_p[static_cast<std::size_t>(j) * nxu + i]; };
  const DonorCellFlux flux{gamma};
  const GhostAccess any{this};
  const PlainAccess in_range{f_.u.data(), f_.v.data(), nxu, static_cast<std::size_t>(nx_)};
  const auto u_face = [=, this](int i, int j, const auto& a) RISER_INLINE {
    const double uc = a.U(i, j);
    const double ur = 0.5 * (uc + a.U(i + 1, j));
    const double ul = 0.5 * (a.U(i - 1, j) + uc);
    const double er = a.C(eps, i, j);
    const double el = a.C(eps, i - 1, j);
    const double vt = 0.5 * (a.V(i - 1, j + 1) + a.V(i, j + 1));
    const double vb = 0.5 * (a.V(i - 1, j) + a.V(i, j));
    const double et = EpsCorner(a, eps, i, j + 1);
    const double eb = EpsCorner(a, eps, i, j);
    const double momentum =
        (flux(er, ur, uc, a.U(i + 1, j)) - flux(el, ul, a.U(i - 1, j), uc)) / dx +
        (flux(et, vt, uc, a.U(i, j + 1)) - flux(eb, vb, a.U(i, j - 1), uc)) / dy;
    const double mass = (er * ur - el * ul) / dx + (et * vt - eb * vb) / dy;
    const double eps_f = 0.5 * (el + er);
    const double conv = (momentum - uc * mass) / eps_f;
    const double visc =
        (a.C(tau_xx, i, j) - a.C(tau_xx, i - 1, j)) / dx + (tau_xy(i, j + 1) - tau_xy(i, j)) / dy;
    const double s = drag ? 0.5 * (a.C(drag_x, i - 1, j) + a.C(drag_x, i, j)) : 0.0;
    const double damp = damp_u[static_cast<std::size_t>(j) * nxu + static_cast<std::size_t>(i)];
    const double gp = incremental ? (a.C(p_old, i, j) - a.C(p_old, i - 1, j)) / dx : 0.0;
    return uc + damp * dt * (-conv + (visc - s) / (eps_f * rho) - gp / rho);
  };
  const int i0 = periodic_x_ ? 0 : 1;
  // Faces with every stencil point in range: rows 1 .. ny - 2, columns 1 .. nx - 1.
#pragma omp parallel for schedule(static) if (parallel_rows_)
  for (int j = 0; j < ny_; ++j) {
    double* out = u_star_.data() + static_cast<std::size_t>(j) * nxu;
    const bool row_in = j >= 1 && j <= ny_ - 2;
    const auto face = u_face;
    const PlainAccess plain_access = in_range;
    SplitRangeSimd(i0, nx_, 1, row_in ? nx_ - 1 : -1, [&](int i, auto plain) RISER_INLINE {
      if constexpr (decltype(plain)::value) {
        out[i] = face(i, j, plain_access);
      } else {
        out[i] = u_face(i, j, any);
      }
    });
    if (periodic_x_) {
      u_star_[f_.u_index(nx_, j)] = u_star_[f_.u_index(0, j)];
    } else {
      u_star_[f_.u_index(0, j)] = 0.0;
      u_star_[f_.u_index(nx_, j)] = 0.0;
    }
  }
}

// y-momentum on the v faces; face (i, j) sits between cells (i, j-1) and (i, j). With an outlet
// the top face j = ny is predicted too (its missing upper cell takes zero-gradient values).
void GasSolver::PredictV(double dt, double gamma) {
  const bool drag = p_.models.two_way_coupling;
  const bool incremental = opt_.incremental_pressure;
  if (drag) {
    incremental ? PredictVWith<true, true>(dt, gamma) : PredictVWith<true, false>(dt, gamma);
  } else {
    incremental ? PredictVWith<false, true>(dt, gamma) : PredictVWith<false, false>(dt, gamma);
  }
}

template <bool kDrag, bool kIncremental>
void GasSolver::PredictVWith(double dt, double gamma) {
  const double rho = p_.rho_g;
  constexpr bool drag = kDrag;
  // Raw pointers and local copies of the members, as in PredictU.
  const double dx = dx_;
  const double dy = dy_;
  const int ny = ny_;
  const bool periodic_y = periodic_y_;
  const double* eps = f_.eps_g.data();
  const double* tau_yy = tau_yy_.data();
  const double* tau_xy_p = tau_xy_.data();
  const double* drag_y = f_.drag_y.data();
  const auto nxu = static_cast<std::size_t>(nx_ + 1);
  const auto nxc = static_cast<std::size_t>(nx_);
  const double* damp_v = damp_v_.data();
  constexpr bool incremental = kIncremental;
  const double* p_old = phi_old_.data();
  auto tau_xy = [=](int i, int j)
                    RISER_INLINE { return tau_xy_p[static_cast<std::size_t>(j) * nxu + i]; };
  const DonorCellFlux flux{gamma};
  const GhostAccess any{this};
  const PlainAccess in_range{f_.u.data(), f_.v.data(), nxu, nxc};
  const double gy = periodic_y_ ? 0.0 : -p_.gravity;
  const auto v_face = [=, this](int i, int j, const auto& a) RISER_INLINE {
    const double vc = a.V(i, j);
    const double vt = 0.5 * (vc + a.V(i, j + 1));
    const double vb = 0.5 * (a.V(i, j - 1) + vc);
    const double et = a.C(eps, i, j);
    const double eb = a.C(eps, i, j - 1);
    const double ur = 0.5 * (a.U(i + 1, j - 1) + a.U(i + 1, j));
    const double ul = 0.5 * (a.U(i, j - 1) + a.U(i, j));
    const double er = EpsCorner(a, eps, i + 1, j);
    const double el = EpsCorner(a, eps, i, j);
    const double momentum =
        (flux(et, vt, vc, a.V(i, j + 1)) - flux(eb, vb, a.V(i, j - 1), vc)) / dy +
        (flux(er, ur, vc, a.V(i + 1, j)) - flux(el, ul, a.V(i - 1, j), vc)) / dx;
    const double mass = (et * vt - eb * vb) / dy + (er * ur - el * ul) / dx;
    const double eps_f = 0.5 * (eb + et);
    const double conv = (momentum - vc * mass) / eps_f;
    const double visc =
        (tau_xy(i + 1, j) - tau_xy(i, j)) / dx + (a.C(tau_yy, i, j) - a.C(tau_yy, i, j - 1)) / dy;
    const double s = drag ? 0.5 * (a.C(drag_y, i, j - 1) + a.C(drag_y, i, j)) : 0.0;
    const double damp = damp_v[static_cast<std::size_t>(j) * nxc + static_cast<std::size_t>(i)];
    double gp = 0.0;
    if (incremental) {
      // The outlet face: p_gauge = 0 half a cell above the last centre, i.e. the ghost -p. It is
      // never an interior face (a constant false there, which keeps a select out of that loop).
      constexpr bool kInterior = std::is_same_v<std::decay_t<decltype(a)>, PlainAccess>;
      const double pb = a.C(p_old, i, j - 1);
      const double pt = !kInterior && !periodic_y && j == ny ? -pb : a.C(p_old, i, j);
      gp = (pt - pb) / dy;
    }
    return vc + damp * dt * (-conv + (visc - s) / (eps_f * rho) + gy - gp / rho);
  };
  const int j0 = periodic_y_ ? 0 : 1;
  const int j1 = periodic_y_ ? ny_ - 1 : ny_;
  // Faces with every stencil point in range: rows 1 .. ny - 1, columns 1 .. nx - 2.
#pragma omp parallel for schedule(static) if (parallel_rows_)
  for (int j = j0; j <= j1; ++j) {
    double* out = v_star_.data() + static_cast<std::size_t>(j) * nxc;
    const bool row_in = j >= 1 && j <= ny_ - 1;
    SplitRangeSimd(0, nx_, 1, row_in ? nx_ - 2 : -1, [&](int i, auto plain) RISER_INLINE {
      if constexpr (decltype(plain)::value) {
        out[i] = v_face(i, j, in_range);
      } else {
        out[i] = v_face(i, j, any);
      }
    });
  }
  SetVStarEndRows();
}

// The v* faces PredictV leaves out: periodic in y the top row repeats the bottom one; with an
// inlet the bottom row keeps its prescribed v.
void GasSolver::SetVStarEndRows() {
  for (int i = 0; i < nx_; ++i) {
    if (periodic_y_) {
      v_star_[f_.v_index(i, ny_)] = v_star_[f_.v_index(i, 0)];
    } else {
      v_star_[f_.v_index(i, 0)] = f_.v[f_.v_index(i, 0)];
    }
  }
}

// Projection (Chorin, full pressure): A p = -(rho/dt) [D(eps u*) + (eps^{n+1} - eps^n)/dt] with
// the face coefficients eps_f d_f (gas_pressure.h), then u^{n+1} = u* - d_f (dt/rho) grad p
// (d_f = 1 without implicit drag), the outlet face with the half-cell gradient to p_out. The face
// eps are those of the operator, so the corrected velocity satisfies the discrete continuity to
// the solver's residual.
void GasSolver::Project(double dt, std::uint64_t step, double time_s) {
  const auto t0 = std::chrono::steady_clock::now();
  const bool reassembled = pressure_.SetFaceCoefficients(coeff_x_, coeff_y_);
  const double div_before = ProjectionRhs(dt);
  // Incremental: the system is solved for the increment dphi (first guess 0) and the correction
  // applies dphi; otherwise for the pressure itself, from the last one.
  const bool incremental = opt_.incremental_pressure;
  Eigen::VectorXd& x = incremental ? dphi_ : phi_;
  if (incremental) dphi_.setZero();
  double residual = 0;
  const PressureSolveStats ps = SolvePressure(dt, x, step, time_s, residual);
  const auto t1 = std::chrono::steady_clock::now();
  CorrectVelocity(dt, x);
  if (incremental) phi_ += dphi_;
  const double offset = GaugeOffset();
  for (std::size_t c = 0; c < f_.p.size(); ++c)
    f_.p[c] = phi_[static_cast<Eigen::Index>(c)] + offset;

  stats_.pressure_iterations = ps.iterations;
  stats_.pressure_residual = residual;
  stats_.pressure_relative_residual = ps.relative_residual;
  stats_.pressure_reassembled = reassembled;
  stats_.pressure_refactorized = ps.refactorized;
  stats_.divergence_before = div_before;
  stats_.pressure_seconds = Seconds(t0, t1);
}

// rhs_ = -(rho/dt) [D(eps u*) + (eps^{n+1} - eps^n)/dt], shifted to zero mean when the operator
// is singular; returns the largest |D(eps u*) + d eps/dt| [1/s].
double GasSolver::ProjectionRhs(double dt) {
  const double rho = p_.rho_g;
  const std::vector<double>& eps = f_.eps_g;
  const double* us = u_star_.data();
  const double* vs = v_star_.data();
  const double* eb_old = eps_before_.data();
  const double dx = dx_;
  const double dy = dy_;
  const auto nxu = static_cast<std::size_t>(nx_ + 1);
  const auto nxc = static_cast<std::size_t>(nx_);
  double* rhs = rhs_.data();
  double div_before = 0;
  for (int j = 0; j < ny_; ++j) {
    // Cells with i in [1, nx - 2] and j in [1, ny - 2] have their four neighbours in range.
    const bool row_in = j >= 1 && j <= ny_ - 2;
    const std::size_t row = static_cast<std::size_t>(j) * nxc;
    const double* ur = us + static_cast<std::size_t>(j) * nxu;
    const double* vr = vs + row;
    const auto cell = [&](int i, auto in_range) RISER_INLINE {
      const std::size_t c = row + static_cast<std::size_t>(i);
      const auto [el, er, eb, et] = FaceVoidFractions<decltype(in_range)::value>(eps, i, j);
      const double d = (er * ur[i + 1] - el * ur[i]) / dx + (et * vr[i + nxc] - eb * vr[i]) / dy +
                       (eps[c] - eb_old[c]) / dt;
      rhs[c] = -rho / dt * d;
      return std::abs(d);
    };
    if (!row_in || nx_ < 3) {
      for (int i = 0; i < nx_; ++i) div_before = std::max(div_before, cell(i, std::false_type{}));
      continue;
    }
    div_before = std::max(div_before, cell(0, std::false_type{}));
    // A max reduction that skips NaN like std::max: exact and order-free (see MaxAbs).
#pragma omp simd reduction(max : div_before)
    for (int i = 1; i <= nx_ - 2; ++i) {
      const double a = cell(i, std::true_type{});
      div_before = a > div_before ? a : div_before;
    }
    div_before = std::max(div_before, cell(nx_ - 1, std::false_type{}));
  }
  if (pressure_.singular()) {
    // The sum in cell order, as one sequential chain: its rounding fixes the bits of the shift.
    double sum = 0;
    for (Eigen::Index c = 0; c < rhs_.size(); ++c) sum += rhs[c];
    rhs_.array() -= sum / static_cast<double>(rhs_.size());
  }
  return div_before;
}

// Solves A x = rhs_ from the first guess x; residual receives the continuity residual in units of
// U_ref / h. Throws DivergenceError when that exceeds the pressure tolerance.
PressureSolveStats GasSolver::SolvePressure(double dt, Eigen::VectorXd& x, std::uint64_t step,
                                            double time_s, double& residual) {
  // A residual r of the pressure system leaves the continuity residual (dt / rho) r in its cell;
  // the tolerance asks the largest to stay below tol U_ref / h.
  const double u_ref =
      std::max({std::abs(p_.superficial_velocity), MaxAbs(u_star_), MaxAbs(v_star_)});
  const double h = std::min(dx_, dy_);
  const double to_continuity = dt / p_.rho_g * h / std::max(u_ref, 1e-300);
  const double target = opt_.pressure_tolerance / to_continuity;
  const PressureSolveStats ps = pressure_.Solve(rhs_, x, target);
  residual = ps.residual_norm * to_continuity;
  if (!(residual <= opt_.pressure_tolerance)) {
    std::ostringstream os;
    os.precision(3);
    os << "gas pressure solve did not converge: continuity residual " << residual
       << " of U/h (relative residual " << ps.relative_residual << ") after " << ps.iterations
       << " iterations (tolerance " << opt_.pressure_tolerance << ")";
    throw DivergenceError(os.str(), step, time_s);
  }
  return ps;
}

// u^{n+1} = u* - d_f (dt / rho) grad x: the predictor's drag factor applies to the pressure
// correction too (UpdateDragDamping); the incremental projection corrects by the undamped
// (dt / rho) grad dphi.
void GasSolver::CorrectVelocity(double dt, const Eigen::VectorXd& x) {
  // kd = k d_f for the full pressure, k for the increment: the two are separate loops (a constant
  // switch), so that the interior rows vectorise without a select.
  if (opt_.incremental_pressure) {
    CorrectVelocityWith<false>(dt, x);
  } else {
    CorrectVelocityWith<true>(dt, x);
  }
}

template <bool kDampCorrection>
void GasSolver::CorrectVelocityWith(double dt, const Eigen::VectorXd& x) {
  const double* pc = x.data();
  const double k = dt / p_.rho_g;
  const double dx = dx_;
  const double dy = dy_;
  const auto nxu = static_cast<std::size_t>(nx_ + 1);
  const auto nxc = static_cast<std::size_t>(nx_);
  const double* du = damp_u_.data();
  const double* dv = damp_v_.data();
  const double* us = u_star_.data();
  const double* vs = v_star_.data();
  double* u = f_.u.data();
  double* v = f_.v.data();
  const auto kd_of = [k](const double* d, std::size_t f) RISER_INLINE {
    if constexpr (kDampCorrection) {
      return k * d[f];
    } else {
      (void)d;
      (void)f;
      return k;
    }
  };
  // u-face (i, j) between cells (i - 1, j) and (i, j); the faces 0 and nx are walls, or with
  // periodic x one face whose left cell is nx - 1 and whose damping is that of face 0.
  for (int j = 0; j < ny_; ++j) {
    const std::size_t ur = static_cast<std::size_t>(j) * nxu;
    const double* pr = pc + static_cast<std::size_t>(j) * nxc;
#pragma omp simd
    for (int i = 1; i < nx_; ++i) {
      const std::size_t fi = ur + static_cast<std::size_t>(i);
      u[fi] = us[fi] - kd_of(du, fi) * (pr[i] - pr[i - 1]) / dx;
    }
    if (periodic_x_) {
      for (const int i : {0, nx_}) {
        const std::size_t fi = ur + static_cast<std::size_t>(i);
        u[fi] = us[fi] - kd_of(du, ur) * (pr[0] - pr[nx_ - 1]) / dx;
      }
    } else {
      u[ur] = 0.0;
      u[ur + nxc] = 0.0;
    }
  }
  // v-face (i, j) between cells (i, j - 1) and (i, j). Periodic y: rows 0 and ny are one face
  // row, below it row ny - 1 and its damping that of row 0. Otherwise row 0 keeps the inlet v*
  // and row ny (the outlet) takes the half-cell gradient to p_gauge = 0 above the last centre.
  for (int j = 0; j <= ny_; ++j) {
    const std::size_t vr = static_cast<std::size_t>(j) * nxc;
    const bool wrapped = periodic_y_ && (j == 0 || j == ny_);
    if (j >= 1 && j <= ny_ - 1) {
      const double* pt = pc + vr;
      const double* pb = pt - nxc;
#pragma omp simd
      for (int i = 0; i < nx_; ++i) {
        const std::size_t fi = vr + static_cast<std::size_t>(i);
        v[fi] = vs[fi] - kd_of(dv, fi) * (pt[i] - pb[i]) / dy;
      }
    } else if (wrapped) {
      const double* pt = pc;
      const double* pb = pc + static_cast<std::size_t>(ny_ - 1) * nxc;
      for (int i = 0; i < nx_; ++i) {
        const std::size_t fi = vr + static_cast<std::size_t>(i);
        v[fi] = vs[fi] - kd_of(dv, static_cast<std::size_t>(i)) * (pt[i] - pb[i]) / dy;
      }
    } else if (j == 0) {
      for (int i = 0; i < nx_; ++i)
        v[static_cast<std::size_t>(i)] = vs[static_cast<std::size_t>(i)];
    } else {
      const double* pb = pc + static_cast<std::size_t>(ny_ - 1) * nxc;
      for (int i = 0; i < nx_; ++i) {
        const std::size_t fi = vr + static_cast<std::size_t>(i);
        v[fi] = vs[fi] + kd_of(dv, fi) * 2.0 * pb[i] / dy;
      }
    }
  }
}

std::vector<double> GasSolver::Divergence() const {
  std::vector<double> d(f_.grid.cells(), 0.0);
  const std::vector<double>& eps = eps_now_;
  const double* u = f_.u.data();
  const double* v = f_.v.data();
  const double* eb_old = eps_before_.data();
  const double dx = dx_;
  const double dy = dy_;
  const double dt = dt_last_;
  const auto nxu = static_cast<std::size_t>(nx_ + 1);
  const auto nxc = static_cast<std::size_t>(nx_);
  double* out = d.data();
  for (int j = 0; j < ny_; ++j) {
    // Cells with i in [1, nx - 2] and j in [1, ny - 2] have their four neighbours in range.
    const bool row_in = j >= 1 && j <= ny_ - 2;
    const std::size_t row = static_cast<std::size_t>(j) * nxc;
    const double* ur = u + static_cast<std::size_t>(j) * nxu;
    const double* vr = v + row;
    // d eps / dt enters once a step has been taken (dt_last_ > 0); a constant switch of the loop.
    const auto cell_with = [&](auto with_time) RISER_INLINE {
      return [&, with_time](int i, auto in_range) RISER_INLINE {
        const std::size_t c = row + static_cast<std::size_t>(i);
        const auto [el, er, eb, et] = FaceVoidFractions<decltype(in_range)::value>(eps, i, j);
        double time_term = 0.0;
        if constexpr (decltype(with_time)::value) time_term = (eps[c] - eb_old[c]) / dt;
        out[c] =
            (er * ur[i + 1] - el * ur[i]) / dx + (et * vr[i + nxc] - eb * vr[i]) / dy + time_term;
      };
    };
    if (dt > 0) {
      SplitRangeSimd(0, nx_, 1, row_in ? nx_ - 2 : -1, cell_with(std::true_type{}));
    } else {
      SplitRangeSimd(0, nx_, 1, row_in ? nx_ - 2 : -1, cell_with(std::false_type{}));
    }
  }
  return d;
}

double GasSolver::InflowMassFlux() const {
  if (periodic_y_) return 0.0;
  double m = 0;
  for (int i = 0; i < nx_; ++i) m += eps_now_[f_.grid.cell(i, 0)] * f_.v[f_.v_index(i, 0)];
  return p_.rho_g * m * dx_;
}

double GasSolver::OutflowMassFlux() const {
  if (periodic_y_) return 0.0;
  double m = 0;
  for (int i = 0; i < nx_; ++i) {
    m += eps_now_[f_.grid.cell(i, ny_ - 1)] * f_.v[f_.v_index(i, ny_)];
  }
  return p_.rho_g * m * dx_;
}

void GasSolver::Check(std::uint64_t step, double time_s) const {
  auto fail = [&](const char* what, double value, int i, int j, const char* extra) {
    std::ostringstream os;
    os.precision(6);
    os << what << " = " << value << " at (" << i << ", " << j << ")" << extra;
    throw DivergenceError(os.str(), step, time_s);
  };
  const double lim = velocity_limit_;
  // The vectorised scans find whether anything is wrong; the loops below then find where.
  const auto within = [lim](double x) { return std::abs(x) <= lim; };  // false for NaN
  const auto finite = [](double x) { return std::abs(x) <= std::numeric_limits<double>::max(); };
  if (!AnyFails(f_.u, within) && !AnyFails(f_.v, within) && !AnyFails(f_.p, finite)) return;
  std::ostringstream bound;
  bound << " exceeds the bound " << lim << " m/s (" << opt_.velocity_limit_factor
        << " x max(U_g, 1 m/s))";
  for (int j = 0; j < ny_; ++j) {
    for (int i = 0; i <= nx_; ++i) {
      const double x = f_.u[f_.u_index(i, j)];
      if (!std::isfinite(x)) fail("non-finite gas velocity u", x, i, j, "");
      if (std::abs(x) > lim) fail("gas velocity |u|", std::abs(x), i, j, bound.str().c_str());
    }
  }
  for (int j = 0; j <= ny_; ++j) {
    for (int i = 0; i < nx_; ++i) {
      const double x = f_.v[f_.v_index(i, j)];
      if (!std::isfinite(x)) fail("non-finite gas velocity v", x, i, j, "");
      if (std::abs(x) > lim) fail("gas velocity |v|", std::abs(x), i, j, bound.str().c_str());
    }
  }
  for (int j = 0; j < ny_; ++j) {
    for (int i = 0; i < nx_; ++i) {
      const double x = f_.p[f_.grid.cell(i, j)];
      if (!std::isfinite(x)) fail("non-finite gas pressure", x, i, j, "");
    }
  }
}

// Throws DivergenceError for a non-positive or non-finite dt, eps_g outside (0, 1] or a
// non-finite interphase source.
void GasSolver::CheckInputs(double dt, std::uint64_t step, double time_s) const {
  if (!(dt > 0) || !std::isfinite(dt)) {
    std::ostringstream os;
    os << "invalid gas time step dt = " << dt << " s";
    throw DivergenceError(os.str(), step, time_s);
  }
  const auto in_unit = [](double e) { return e > 0.0 && e <= 1.0; };
  const bool eps_bad = AnyFails(f_.eps_g, in_unit);  // vectorised; the loop finds where
  for (std::size_t c = 0; eps_bad && c < f_.eps_g.size(); ++c) {
    const double e = f_.eps_g[c];
    if (!in_unit(e)) {
      std::ostringstream os;
      os << "void fraction eps_g = " << e << " outside (0, 1] in cell " << c;
      throw DivergenceError(os.str(), step, time_s);
    }
  }
  if (!p_.models.two_way_coupling) return;
  const auto finite = [](double x) { return std::abs(x) <= std::numeric_limits<double>::max(); };
  if (!AnyFails(f_.drag_x, finite) && !AnyFails(f_.drag_y, finite)) return;
  for (std::size_t c = 0; c < f_.drag_x.size(); ++c) {
    if (!std::isfinite(f_.drag_x[c]) || !std::isfinite(f_.drag_y[c])) {
      std::ostringstream os;
      os << "non-finite interphase source S_p-g = (" << f_.drag_x[c] << ", " << f_.drag_y[c]
         << ") N/m^3 in cell (" << c % static_cast<std::size_t>(nx_) << ", "
         << c / static_cast<std::size_t>(nx_) << ")";
      throw DivergenceError(os.str(), step, time_s);
    }
  }
}

// stats_.cfl and stats_.viscous_number of dt; throws DivergenceError when either exceeds its
// stability limit (unless the step limits are off).
void GasSolver::CheckStepLimits(double dt, std::uint64_t step, double time_s) {
  stats_.cfl = dt * MaxConvectiveRate();
  stats_.viscous_number = dt * MaxViscousRate();
  const char* why = p_.adaptive_dt ? "dt_min_s forces it" : "adaptive time stepping is off";
  if (opt_.enforce_step_limits && stats_.cfl > kCflLimit) {
    std::ostringstream os;
    os.precision(4);
    os << "time step dt = " << dt << " s gives a convective CFL number of " << stats_.cfl
       << ", above the stability limit " << kCflLimit << " (" << why
       << "; the largest stable step is " << dt * kCflLimit / stats_.cfl << " s)";
    throw DivergenceError(os.str(), step, time_s);
  }
  if (opt_.enforce_step_limits && stats_.viscous_number > kViscousLimit) {
    std::ostringstream os;
    os.precision(4);
    os << "time step dt = " << dt << " s gives a viscous CFL number nu dt (1/dx^2 + 1/dy^2) of "
       << stats_.viscous_number << ", above the stability limit " << kViscousLimit << " (" << why
       << "; the largest stable step is " << dt * kViscousLimit / stats_.viscous_number << " s)";
    throw DivergenceError(os.str(), step, time_s);
  }
}

// The donor-cell blend of the predictor: the largest face Courant number, at most 1.
double GasSolver::DonorCellGamma(double dt) const {
  // max_k (|u_k| dt / dx) = (max_k |u_k|) dt / dx exactly: rounding is monotone, so the scaled
  // maximum is the maximum of the scaled values, bit for bit.
  const double cx = MaxAbs(f_.u) * dt / dx_;
  const double cy = MaxAbs(f_.v) * dt / dy_;
  return std::min(1.0, std::max(cx, cy));
}

void GasSolver::Step(double dt, std::uint64_t step, double time_s) {
  const auto t0 = std::chrono::steady_clock::now();
  stats_ = GasStepStats{};
  stats_.step = step;
  stats_.time_s = time_s;
  stats_.dt_s = dt;
  if (!p_.models.gas_solve) return;
  CheckInputs(dt, step, time_s);
  eps_before_.swap(eps_now_);  // eps_before_ takes the last step's eps_g without a copy
  eps_now_ = f_.eps_g;

  ApplyInlet();
  UpdateEddyViscosity();
  CheckStepLimits(dt, step, time_s);
  stats_.donor_cell_gamma = DonorCellGamma(dt);
  ComputeStresses();
  UpdateDragDamping(dt);
  if (opt_.incremental_pressure) phi_old_.assign(phi_.data(), phi_.data() + phi_.size());
  Predict(dt, stats_.donor_cell_gamma);
  Project(dt, step, time_s);
  dt_last_ = dt;
  Check(step, time_s);

  stats_.divergence_linf = MaxAbs(Divergence());
  stats_.inflow_kg_s_m = InflowMassFlux();
  stats_.outflow_kg_s_m = OutflowMassFlux();
  stats_.step_seconds = Seconds(t0, std::chrono::steady_clock::now());
}

}  // namespace riser::solver

namespace riser::solver {

GasSolverState GasSolver::State() const {
  GasSolverState s;
  s.eps_now = eps_now_;
  s.eps_before = eps_before_;
  s.dt_last = dt_last_;
  s.phi.assign(phi_.data(), phi_.data() + phi_.size());
  s.pressure = pressure_.State();
  return s;
}

void GasSolver::Restore(const GasSolverState& s) {
  eps_now_ = s.eps_now;
  eps_before_ = s.eps_before;
  dt_last_ = s.dt_last;
  phi_ = Eigen::Map<const Eigen::VectorXd>(s.phi.data(), static_cast<Eigen::Index>(s.phi.size()));
  pressure_.Restore(s.pressure);
}

}  // namespace riser::solver
