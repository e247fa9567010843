#include "solver/gas_pressure.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>
#include <type_traits>

#include "solver/fixed_order_dot.h"

namespace riser::solver {

namespace {

// x . y in the same order in every build (fixed_order_dot.h): the solve's bits do not depend on
// the SIMD width of -march, as Eigen's dot() and norm() do.
double Dot(const Eigen::VectorXd& x, const Eigen::VectorXd& y) {
  return FixedOrderDot(x.data(), y.data(), static_cast<std::size_t>(x.size()));
}

// The separable preconditioner needs the outlet's Dirichlet face, the multigrid one walls in x as
// well (gas_pressure.h).
PressureMethod EffectiveMethod(PressureMethod method, bool periodic_x, bool periodic_y) {
  const bool matrixless =
      method == PressureMethod::kCgSeparable || method == PressureMethod::kCgMultigrid;
  if (matrixless && periodic_y) return PressureMethod::kCgLaggedLdlt;
  if (method == PressureMethod::kCgMultigrid && periodic_x) return PressureMethod::kCgSeparable;
  return method;
}

}  // namespace

GasPressureSystem::GasPressureSystem(const Grid& grid, bool periodic_x, bool periodic_y,
                                     PressureMethod method, int max_iterations)
    : grid_(grid),
      periodic_x_(periodic_x),
      periodic_y_(periodic_y),
      method_(EffectiveMethod(method, periodic_x, periodic_y)),
      max_iterations_(max_iterations) {
  if (method_ == PressureMethod::kCgSeparable) BuildSeparableBasis();
}

GasPressureSystem::~GasPressureSystem() = default;

void GasPressureSystem::VoidFractionFaceCoefficients(const std::vector<double>& eps_g,
                                                     std::vector<double>& coeff_x,
                                                     std::vector<double>& coeff_y) const {
  const int nx = grid_.nx;
  const int ny = grid_.ny;
  coeff_x.assign(grid_.cells(), 0.0);
  coeff_y.assign(grid_.cells(), 0.0);
  auto eps = [&](int i, int j) { return eps_g[grid_.cell(i, j)]; };
  if (!periodic_x_ && !periodic_y_) {
    // Walls and an outlet (the riser): the same values as the general loop below, row by row in
    // vectorised loops.
    const auto snx = static_cast<std::size_t>(nx);
    for (int j = 0; j < ny; ++j) {
      const std::size_t row = static_cast<std::size_t>(j) * snx;
      const double* e = eps_g.data() + row;
      double* cx = coeff_x.data() + row;
      double* cy = coeff_y.data() + row;
#pragma omp simd
      for (std::size_t i = 0; i < snx - 1; ++i) cx[i] = 0.5 * (e[i] + e[i + 1]);
      if (j + 1 < ny) {
#pragma omp simd
        for (std::size_t i = 0; i < snx; ++i) cy[i] = 0.5 * (e[i] + e[i + snx]);
      } else {
        std::copy_n(e, snx, cy);  // the outlet face: the cell's own eps_g
      }
    }
    return;
  }
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      const std::size_t c = grid_.cell(i, j);
      if (i + 1 < nx) {
        coeff_x[c] = 0.5 * (eps(i, j) + eps(i + 1, j));
      } else if (periodic_x_ && nx > 1) {
        coeff_x[c] = 0.5 * (eps(i, j) + eps(0, j));
      }
      if (j + 1 < ny) {
        coeff_y[c] = 0.5 * (eps(i, j) + eps(i, j + 1));
      } else if (periodic_y_ && ny > 1) {
        coeff_y[c] = 0.5 * (eps(i, j) + eps(i, 0));
      } else if (!periodic_y_) {
        coeff_y[c] = eps(i, j);  // the outlet face: the cell's own eps_g
      }
    }
  }
}

bool GasPressureSystem::SetVoidFraction(const std::vector<double>& eps_g) {
  std::vector<double> kx, ky;
  VoidFractionFaceCoefficients(eps_g, kx, ky);
  return SetFaceCoefficients(kx, ky);
}

bool GasPressureSystem::SetFaceCoefficients(const std::vector<double>& coeff_x,
                                            const std::vector<double>& coeff_y) {
  const std::size_t n = grid_.cells();
  if (coeff_x.size() != n || coeff_y.size() != n) {
    throw std::invalid_argument("GasPressureSystem: face coefficients need one value per cell");
  }
  std::vector<double>& k = coeff_scratch_;
  k.resize(2 * n);
  std::copy(coeff_x.begin(), coeff_x.end(), k.begin());
  std::copy(coeff_y.begin(), coeff_y.end(), k.begin() + static_cast<std::ptrdiff_t>(n));
  if (k == coeff_assembled_) return false;
  Assemble(k);
  coeff_assembled_ = k;
  return true;
}

void GasPressureSystem::Assemble(const std::vector<double>& coeff) {
  AssembleFaces(coeff);
  // kCgSeparable and kCgMultigrid work on the face coefficients alone (StencilProduct) and build
  // no sparse A.
  if (method_ == PressureMethod::kCgSeparable) {
    BuildSeparable(coeff);
    return;
  }
  if (method_ == PressureMethod::kCgMultigrid) {
    multigrid_.Build(grid_.nx, grid_.ny, face_x_.data(), face_y_.data(), diag_.data());
    return;
  }
  FillMatrix();
  PrepareSolver();
}

// face_x_, face_y_ and diag_ from the face coefficients, and (but for the matrix-free methods) the
// off-diagonal triplets of A.
void GasPressureSystem::AssembleFaces(const std::vector<double>& coeff) {
  const int nx = grid_.nx;
  const int ny = grid_.ny;
  const double idx2 = 1.0 / (grid_.dx() * grid_.dx());
  const double idy2 = 1.0 / (grid_.dy() * grid_.dy());
  const auto n = static_cast<Eigen::Index>(grid_.cells());
  const double* kx = coeff.data();
  const double* ky = coeff.data() + n;
  std::vector<Eigen::Triplet<double>>& t = triplets_;
  t.clear();
  t.reserve(static_cast<std::size_t>(n) * 5);
  std::vector<double>& diag = diag_;
  diag.assign(static_cast<std::size_t>(n), 0.0);
  face_x_.assign(static_cast<std::size_t>(n), 0.0);
  face_y_.assign(static_cast<std::size_t>(n), 0.0);
  stencil_zero_.assign(static_cast<std::size_t>(nx), 0.0);  // StencilProduct's absent row
  const bool sparse = !Matrixless();
  if (!sparse && !periodic_x_ && !periodic_y_ && nx >= 2) {
    AssembleFacesWallsOutlet(kx, ky);
    return;
  }
  // Each interior (or periodic) face couples its two cells once: a symmetric assembly by faces.
  auto couple = [&](std::size_t a, std::size_t b, double c) {
    if (sparse) {
      t.emplace_back(static_cast<Eigen::Index>(a), static_cast<Eigen::Index>(b), -c);
      t.emplace_back(static_cast<Eigen::Index>(b), static_cast<Eigen::Index>(a), -c);
    }
    diag[a] += c;
    diag[b] += c;
  };
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      // x-face at the right of cell (i, j).
      const std::size_t c = grid_.cell(i, j);
      if (i + 1 < nx) {
        face_x_[c] = kx[c] * idx2;
        couple(c, grid_.cell(i + 1, j), face_x_[c]);
      } else if (periodic_x_ && nx > 1) {
        face_x_[c] = kx[c] * idx2;
        couple(c, grid_.cell(0, j), face_x_[c]);
      }
      // y-face above cell (i, j).
      if (j + 1 < ny) {
        face_y_[c] = ky[c] * idy2;
        couple(c, grid_.cell(i, j + 1), face_y_[c]);
      } else if (periodic_y_ && ny > 1) {
        face_y_[c] = ky[c] * idy2;
        couple(c, grid_.cell(i, 0), face_y_[c]);
      } else if (!periodic_y_) {
        diag[grid_.cell(i, j)] += 2.0 * ky[c] * idy2;
      }
    }
  }
  // Pins p_00 = 0 (see header), at the scale of cell 0's own coefficients.
  if (periodic_y_) diag[0] += 0.5 * (kx[0] + ky[0]) * (idx2 + idy2);
}

// AssembleFaces for the matrix-free methods with walls and an outlet (the riser): the general
// loop's values, row by row in vectorised loops. diag_ receives each cell's terms in the order
// that loop adds them (the y-face below, the x-face left, the x-face right, the y-face above or the
// outlet), so it has the same bits. Needs nx >= 2; face_x_, face_y_ and diag_ sized and zeroed.
void GasPressureSystem::AssembleFacesWallsOutlet(const double* kx, const double* ky) {
  const int nx = grid_.nx;
  const int ny = grid_.ny;
  const double idx2 = 1.0 / (grid_.dx() * grid_.dx());
  const double idy2 = 1.0 / (grid_.dy() * grid_.dy());
  std::vector<double>& diag = diag_;
  const auto snx = static_cast<std::size_t>(nx);
  for (int j = 0; j < ny; ++j) {
    const std::size_t row = static_cast<std::size_t>(j) * snx;
    const double* kxr = kx + row;
    const double* kyr = ky + row;
    double* fx = face_x_.data() + row;
    double* fy = face_y_.data() + row;
    double* dg = diag.data() + row;
    const double* fy_below = j > 0 ? face_y_.data() + row - snx : nullptr;
#pragma omp simd
    for (std::size_t i = 0; i < snx - 1; ++i) fx[i] = kxr[i] * idx2;
    const bool top = j + 1 == ny;
    if (!top) {
#pragma omp simd
      for (std::size_t i = 0; i < snx; ++i) fy[i] = kyr[i] * idy2;
    }
    const auto cell = [&](std::size_t i) {
      double d = 0.0;
      if (fy_below != nullptr) d += fy_below[i];
      if (i > 0) d += fx[i - 1];
      if (i + 1 < snx) d += fx[i];
      d += top ? 2.0 * kyr[i] * idy2 : fy[i];
      dg[i] = d;
    };
    cell(0);
    if (fy_below != nullptr && !top) {
#pragma omp simd
      for (std::size_t i = 1; i < snx - 1; ++i) {
        dg[i] = ((0.0 + fy_below[i]) + fx[i - 1]) + fx[i] + fy[i];
      }
    } else {
      for (std::size_t i = 1; i + 1 < snx; ++i) cell(i);
    }
    cell(snx - 1);
  }
}

// a_ from the off-diagonal triplets and diag_.
void GasPressureSystem::FillMatrix() {
  std::vector<Eigen::Triplet<double>>& t = triplets_;
  const auto n = static_cast<Eigen::Index>(grid_.cells());
  for (Eigen::Index k = 0; k < n; ++k) t.emplace_back(k, k, diag_[static_cast<std::size_t>(k)]);
  if (value_slot_.size() == t.size()) {
    // The pattern depends on the grid only: after the first assembly the triplets (the same list
    // in the same order) go straight to their slots in A's value array, summed in triplet order
    // as setFromTriplets sums duplicates, so A is bit for bit the matrix setFromTriplets builds.
    double* values = a_.valuePtr();
    for (const std::size_t slot : value_slot_) values[slot] = 0.0;
    for (std::size_t k = 0; k < t.size(); ++k) values[value_slot_[k]] += t[k].value();
  } else {
    a_.resize(n, n);
    a_.setFromTriplets(t.begin(), t.end());
    a_.makeCompressed();
    value_slot_.resize(t.size());
    const double* values = a_.valuePtr();
    for (std::size_t k = 0; k < t.size(); ++k) {
      value_slot_[k] = static_cast<std::size_t>(&a_.coeffRef(t[k].row(), t[k].col()) - values);
    }
  }
}

// The method's factorisation or preconditioner of the new a_.
void GasPressureSystem::PrepareSolver() {
  switch (method_) {
    case PressureMethod::kLdlt:
      Factorize();
      break;
    case PressureMethod::kCgLaggedLdlt:
      break;  // refactorised in Solve only when the lagged factor no longer preconditions well
    case PressureMethod::kCgSeparable:
    case PressureMethod::kCgMultigrid:
      break;  // built in Assemble
    case PressureMethod::kCgIncompleteCholesky:
      cg_ic_.setMaxIterations(max_iterations_);
      cg_ic_.compute(a_);
      break;
    case PressureMethod::kCgDiagonal:
      cg_diag_.setMaxIterations(max_iterations_);
      cg_diag_.compute(a_);
      break;
  }
}

void GasPressureSystem::Factorize() {
  if (!pattern_analyzed_) {
    ldlt_.analyzePattern(a_);
    pattern_analyzed_ = true;
  }
  ldlt_.factorize(a_);
  just_factorized_ = true;
  coeff_factorized_ = coeff_assembled_;
}

PressureSystemState GasPressureSystem::State() const {
  return {coeff_assembled_, coeff_factorized_, refactor_next_, just_factorized_, stale_iterations_};
}

void GasPressureSystem::Restore(const PressureSystemState& s) {
  const std::size_t size = 2 * grid_.cells();
  for (const std::vector<double>* k : {&s.coeff_assembled, &s.coeff_factorized}) {
    if (!k->empty() && k->size() != size) {
      throw std::invalid_argument("GasPressureSystem::Restore: " + std::to_string(k->size()) +
                                  " face coefficients, the grid needs " + std::to_string(size));
    }
  }
  if (method_ == PressureMethod::kCgLaggedLdlt && !s.coeff_factorized.empty()) {
    // The lagged preconditioner is the factorisation of an older operator: rebuild that one first.
    coeff_assembled_ = s.coeff_factorized;
    Assemble(s.coeff_factorized);
    Factorize();
  }
  if (!s.coeff_assembled.empty()) {
    coeff_assembled_ = s.coeff_assembled;
    Assemble(s.coeff_assembled);
  }
  refactor_next_ = s.refactor_next;
  just_factorized_ = s.just_factorized;
  stale_iterations_ = s.stale_iterations;
}

// Preconditioned CG, z = precondition(r). Stops on the max-norm of the recursive residual, then
// checks the true residual and restarts from it if round-off made them drift.
template <class Product, class Precondition>
int GasPressureSystem::Pcg(const Eigen::VectorXd& b, Eigen::VectorXd& x, double target_residual,
                           const Product& product, const Precondition& precondition) {
  int it = 0;
  Eigen::VectorXd ad(b.size());
  for (int restart = 0; restart < 3; ++restart) {
    product(x, ad);
    Eigen::VectorXd r = b - ad;
    if (r.lpNorm<Eigen::Infinity>() < target_residual) return it;
    Eigen::VectorXd z(r.size());
    precondition(r, z);
    Eigen::VectorXd d = z;
    double rz = Dot(r, z);
    while (it < max_iterations_) {
      ++it;
      product(d, ad);
      const double alpha = rz / Dot(d, ad);
      x += alpha * d;
      r -= alpha * ad;
      if (r.lpNorm<Eigen::Infinity>() < target_residual) break;
      precondition(r, z);
      const double rz_new = Dot(r, z);
      d = z + (rz_new / rz) * d;
      rz = rz_new;
    }
    if (it >= max_iterations_) break;
  }
  return it;
}

// y = A x from the face coefficients, row by row: the interior cells of a row in one vectorised
// loop, the first and last (wall or periodic neighbour) after it. The terms of each cell are summed
// in one fixed order.
void GasPressureSystem::StencilProduct(const Eigen::VectorXd& xv, Eigen::VectorXd& yv) const {
  const int nx = grid_.nx;
  const int ny = grid_.ny;
  const auto snx = static_cast<std::size_t>(nx);
  const double* x = xv.data();
  double* y = yv.data();
  const double* d = diag_.data();
  const double* fx = face_x_.data();
  const double* fy = face_y_.data();
  const double* zero = stencil_zero_.data();  // nx zeros (Assemble)
  for (int j = 0; j < ny; ++j) {
    const std::size_t row = static_cast<std::size_t>(j) * snx;
    // Neighbour rows and the coefficients of the faces to them: none at a non-periodic end (the
    // coefficient row of zeros then multiplies a row of zeros).
    const bool has_n = j + 1 < ny || (periodic_y_ && ny > 1);
    const bool has_s = j > 0 || (periodic_y_ && ny > 1);
    const std::size_t rn = j + 1 < ny ? row + snx : 0;
    const std::size_t rs = j > 0 ? row - snx : static_cast<std::size_t>(ny - 1) * snx;
    const double* xn = has_n ? x + rn : zero;
    const double* xs = has_s ? x + rs : zero;
    const double* fn = has_n ? fy + row : zero;
    const double* fs = has_s ? fy + rs : zero;
    const double* xr = x + row;
    const double* fr = fx + row;
    const double* dr = d + row;
    double* yr = y + row;
    const auto cell = [&](int i, int ie, int iw) {
      const auto si = static_cast<std::size_t>(i);
      yr[si] =
          dr[si] * xr[si] - fr[si] * xr[ie] - fr[iw] * xr[iw] - fn[si] * xn[si] - fs[si] * xs[si];
    };
#pragma omp simd
    for (int i = 1; i < nx - 1; ++i) {
      const auto si = static_cast<std::size_t>(i);
      yr[si] = dr[si] * xr[si] - fr[si] * xr[si + 1] - fr[si - 1] * xr[si - 1] - fn[si] * xn[si] -
               fs[si] * xs[si];
    }
    // The first and last cells, whose west and east neighbours across the row's end are the
    // periodic ones. With walls that face does not exist: its coefficient fr[nx - 1] is 0, so the
    // term fr[nx - 1] * x[wrapped neighbour] adds exactly 0 for finite x (a non-finite x makes
    // the residual non-finite anyway, which Solve's caller reports). nx = 1 has no x-face at all
    // (fr[0] = 0).
    cell(0, nx > 1 ? 1 : 0, nx - 1);
    if (nx > 1) cell(nx - 1, 0, nx - 2);
  }
}

// The unit x Laplacian of one row, (L q)_i = sum over the x-faces of cell i of (q_i - q_nb) (walls:
// no face beyond the first and last cell; periodic: the face between the last and the first), and
// its eigendecomposition L = Q diag(lambda) Q^T. Walls give the DCT-II vectors
// cos(pi k (i + 1/2) / nx) with lambda_k = 2 - 2 cos(pi k / nx); the numerical eigensolver covers
// both kinds with one code path, and is run once.
void GasPressureSystem::BuildSeparableBasis() {
  const int nx = grid_.nx;
  Eigen::MatrixXd l = Eigen::MatrixXd::Zero(nx, nx);
  const auto face = [&](int a, int b) {
    l(a, a) += 1.0;
    l(b, b) += 1.0;
    l(a, b) -= 1.0;
    l(b, a) -= 1.0;
  };
  for (int i = 0; i + 1 < nx; ++i) face(i, i + 1);
  if (periodic_x_ && nx > 1) face(nx - 1, 0);  // nx = 2: the second face between the two cells
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(l);
  const auto n = static_cast<std::size_t>(nx);
  const Eigen::MatrixXd& vec = es.eigenvectors();
  // The constant vector's eigenvalue is 0 up to round-off; M stays positive definite through the
  // outlet term, so a round-off negative is set to 0.
  const auto eigenvalue = [&](std::size_t k) {
    return std::max(0.0, es.eigenvalues()(static_cast<Eigen::Index>(k)));
  };
  // Walls: the eigenvalues 2 - 2 cos(pi k / nx) are distinct and ascending, so column k is the DCT
  // vector of index k, of parity (-1)^k about the centre. The fold takes that from the vectors
  // themselves (to round-off), else the dense transforms are kept.
  sep_fold_ = !periodic_x_ && nx >= 2;
  for (std::size_t k = 0; sep_fold_ && k < n; ++k) {
    const double parity = k % 2 == 0 ? 1.0 : -1.0;
    for (std::size_t i = 0; i < n; ++i) {
      const auto ii = static_cast<Eigen::Index>(i);
      const auto im = static_cast<Eigen::Index>(n - 1 - i);
      const auto kk = static_cast<Eigen::Index>(k);
      if (std::abs(vec(im, kk) - parity * vec(ii, kk)) > 1e-10) sep_fold_ = false;
    }
  }
  if (!sep_fold_) {
    const std::size_t np = SeparableWidth(n);
    sep_width_ = np;
    q_.assign(n * np, 0.0);
    qt_.assign(n * np, 0.0);
    lambda_.assign(np, 0.0);
    sep_valid_.assign(np, 0);
    for (std::size_t k = 0; k < n; ++k) {
      lambda_[k] = eigenvalue(k);
      sep_valid_[k] = 1;
      for (std::size_t i = 0; i < n; ++i) {
        const double v = vec(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(k));
        q_[i * np + k] = v;
        qt_[k * np + i] = v;
      }
    }
    return;
  }
  BuildFoldedSeparableBasis(vec, es.eigenvalues());
}

// The folded basis (sep_fold_, gas_pressure.h) from the eigenvectors vec (columns, ascending
// eigenvalues) of the unit x Laplacian with walls: the even modes' and the odd modes' columns on
// the first half-row, for the forward and the inverse products.
void GasPressureSystem::BuildFoldedSeparableBasis(const Eigen::MatrixXd& vec,
                                                  const Eigen::VectorXd& values) {
  const auto n = static_cast<std::size_t>(grid_.nx);
  const auto eigenvalue = [&](std::size_t k) {
    return std::max(0.0, values(static_cast<Eigen::Index>(k)));
  };
  // The fold reads rows i < h of Q only; the mirrored half is implied by the parity.
  const std::size_t h = (n + 1) / 2;   // sums r_i + r_{n-1-i} (i < n / 2) and the middle r_i
  const std::size_t hd = n / 2;        // differences r_i - r_{n-1-i}
  const std::size_t ne = (n + 1) / 2;  // even modes 0, 2, ...
  const std::size_t no = n / 2;        // odd modes 1, 3, ...
  const std::size_t nep = SeparableWidth(ne);
  const std::size_t nop = SeparableWidth(no);
  const std::size_t hp = SeparableWidth(h);
  const std::size_t hdp = SeparableWidth(hd);
  sep_width_ = nep + nop;
  lambda_.assign(sep_width_, 0.0);
  sep_valid_.assign(sep_width_, 0);
  qe_.assign(h * nep, 0.0);
  qet_.assign(ne * hp, 0.0);
  qo_.assign(hd * nop, 0.0);
  qot_.assign(no * hdp, 0.0);
  for (std::size_t m = 0; m < ne; ++m) {
    const auto k = static_cast<Eigen::Index>(2 * m);
    lambda_[m] = eigenvalue(2 * m);
    sep_valid_[m] = 1;
    for (std::size_t i = 0; i < h; ++i) {
      const double v = vec(static_cast<Eigen::Index>(i), k);
      qe_[i * nep + m] = v;
      qet_[m * hp + i] = v;
    }
  }
  for (std::size_t m = 0; m < no; ++m) {
    const auto k = static_cast<Eigen::Index>(2 * m + 1);
    lambda_[nep + m] = eigenvalue(2 * m + 1);
    sep_valid_[nep + m] = 1;
    for (std::size_t i = 0; i < hd; ++i) {
      const double v = vec(static_cast<Eigen::Index>(i), k);
      qo_[i * nop + m] = v;
      qot_[m * hdp + i] = v;
    }
  }
}

// M from the coefficients k_f: per mode k the tridiagonal system in y
//   (a_j lambda_k / dx^2 + (b_{j-1/2} + b_{j+1/2}) / dy^2 [+ 2 b_top / dy^2 at j = ny - 1]) z_j
//     - b_{j-1/2} / dy^2 z_{j-1} - b_{j+1/2} / dy^2 z_{j+1} = r^_j,
// a_j the mean k_f of the x-faces of row j, b_{j+1/2} that of the y-faces above it (the outlet
// faces for the top row), b_{-1/2} = 0 (the inlet face carries no flux), factored by Thomas'
// elimination (w_0 = d_0; m_j = off_{j-1} / w_{j-1}, w_j = d_j - m_j off_{j-1}). Every pivot is
// positive: M is positive definite (sums of positive face terms and the positive outlet term).
void GasPressureSystem::BuildSeparable(const std::vector<double>& coeff) {
  const int nx = grid_.nx;
  const int ny = grid_.ny;
  const std::size_t np = sep_width_;  // mode slots per row (BuildSeparableBasis)
  const double idx2 = 1.0 / (grid_.dx() * grid_.dx());
  const double idy2 = 1.0 / (grid_.dy() * grid_.dy());
  const int x_faces = periodic_x_ ? (nx > 1 ? nx : 0) : nx - 1;
  const double* kx = coeff.data();
  const double* ky = coeff.data() + grid_.cells();
  std::vector<double> a(static_cast<std::size_t>(ny), 0.0), b_up(static_cast<std::size_t>(ny), 0.0);
  for (int j = 0; j < ny; ++j) {
    const std::size_t row = grid_.cell(0, j);
    double sx = 0;
    for (int i = 0; i < x_faces; ++i) sx += kx[row + static_cast<std::size_t>(i)];
    a[static_cast<std::size_t>(j)] = x_faces > 0 ? sx / x_faces : 0.0;
    double sy = 0;
    for (int i = 0; i < nx; ++i) sy += ky[row + static_cast<std::size_t>(i)];
    b_up[static_cast<std::size_t>(j)] = sy / nx;
  }
  sep_off_.assign(static_cast<std::size_t>(ny), 0.0);
  for (int j = 0; j + 1 < ny; ++j) sep_off_[static_cast<std::size_t>(j)] = -b_up[j] * idy2;
  // Padding slots get m = 0 and 1 / w = 0: they stay 0 and are never read.
  sep_m_.assign(static_cast<std::size_t>(ny) * np, 0.0);
  sep_inv_w_.assign(static_cast<std::size_t>(ny) * np, 0.0);
  for (int j = 0; j < ny; ++j) {
    const auto sj = static_cast<std::size_t>(j);
    const double below = j > 0 ? b_up[sj - 1] : 0.0;
    const double above = j + 1 < ny ? b_up[sj] : 2.0 * b_up[sj];  // outlet: 2 eps / dy^2
    const double dy_part = (below + above) * idy2;
    const double ax = a[sj] * idx2;
    double* m = &sep_m_[sj * np];
    double* inv_w = &sep_inv_w_[sj * np];
    for (std::size_t k = 0; k < np; ++k) {
      if (!sep_valid_[k]) continue;
      double w = ax * lambda_[k] + dy_part;
      if (j > 0) {
        const double off = sep_off_[sj - 1];
        m[k] = off * sep_inv_w_[(sj - 1) * np + k];
        w -= m[k] * off;
      }
      inv_w[k] = 1.0 / w;
    }
  }
  const auto n = static_cast<std::size_t>(nx);
  const auto rows = static_cast<std::size_t>(ny);
  sep_hat_.assign(rows * np, 0.0);
  if (sep_fold_) {
    sep_sum_.assign(rows * ((n + 1) / 2), 0.0);
    sep_diff_.assign(rows * (n / 2), 0.0);
    sep_out_.assign(rows * SeparableWidth((n + 1) / 2), 0.0);
    sep_out_odd_.assign(rows * SeparableWidth(n / 2), 0.0);
  } else {
    sep_out_.assign(rows * SeparableWidth(n), 0.0);
  }
}

namespace {

// out[j * out_stride + k] = sum over i < n of in[j * in_stride + i] * mat[i * np + k], for all
// rows j < rows and k < np (np a multiple of kSeparableBlock): columns in blocks of kSeparableBlock
// held in
// registers, each summed in the order of i, so the bits do not depend on how the loop vectorises.
//
// The packets are GCC vector types of the build's register width V (eight doubles on AVX-512,
// four on AVX2, two on SSE2), kParts of them per block of eight columns: packed IEEE operations
// lane by lane, one rounding each as in scalar code, so every width gives the same bits. A single
// vector wider than the registers (a 64-byte type on AVX2) is lowered through the stack, at a third
// of the speed. kRows rows at a time share the loads of the matrix block, as many as the register
// file holds with the accumulators of kParts packets each.
template <class V, int kParts, int kRows>
void RowsTimesMatrixOf(const double* in, std::size_t in_stride, const double* mat, std::size_t n,
                       std::size_t np, std::size_t rows, double* out, std::size_t out_stride) {
  static_assert(GasPressureSystem::kSeparableBlock == 8 && kParts * sizeof(V) == 64);
  constexpr std::size_t kWidth = sizeof(V) / sizeof(double);
  for (std::size_t kb = 0; kb < np; kb += 8) {
    const double* block = mat + kb;
    // Independent add chains, one per row and part; each output is summed alone, from zero, in the
    // order of i.
    const auto rows_at = [&](std::size_t j, auto row_count) {
      constexpr int kR = decltype(row_count)::value;
      V acc[kR][kParts] = {};
      for (std::size_t i = 0; i < n; ++i) {
        V m[kParts];
#pragma GCC unroll 4
        for (int q = 0; q < kParts; ++q) {
          std::memcpy(&m[q], block + i * np + static_cast<std::size_t>(q) * kWidth, sizeof(V));
        }
#pragma GCC unroll 4
        for (int r = 0; r < kR; ++r) {
          const double x = in[(j + static_cast<std::size_t>(r)) * in_stride + i];
#pragma GCC unroll 4
          for (int q = 0; q < kParts; ++q) acc[r][q] += x * m[q];
        }
      }
#pragma GCC unroll 4
      for (int r = 0; r < kR; ++r) {
#pragma GCC unroll 4
        for (int q = 0; q < kParts; ++q) {
          std::memcpy(out + (j + static_cast<std::size_t>(r)) * out_stride + kb +
                          static_cast<std::size_t>(q) * kWidth,
                      &acc[r][q], sizeof(V));
        }
      }
    };
    std::size_t j = 0;
    for (; j + kRows <= rows; j += kRows) rows_at(j, std::integral_constant<int, kRows>{});
    for (; j < rows; ++j) rows_at(j, std::integral_constant<int, 1>{});
  }
}

void RowsTimesMatrix(const double* in, std::size_t in_stride, const double* mat, std::size_t n,
                     std::size_t np, std::size_t rows, double* out, std::size_t out_stride) {
#if defined(__AVX512F__)
  using V = double __attribute__((vector_size(64)));
  RowsTimesMatrixOf<V, 1, 4>(in, in_stride, mat, n, np, rows, out, out_stride);
#elif defined(__AVX__)
  using V = double __attribute__((vector_size(32)));
  RowsTimesMatrixOf<V, 2, 4>(in, in_stride, mat, n, np, rows, out, out_stride);
#else
  using V = double __attribute__((vector_size(16)));
  RowsTimesMatrixOf<V, 4, 2>(in, in_stride, mat, n, np, rows, out, out_stride);
#endif
}

}  // namespace

// z = M^-1 r: r^ = rows of r times Q, the tridiagonal solves of all modes at once (row by row,
// vectorised over the mode slots), z = rows of z^ times Q^T (RowsTimesMatrix: a fixed order of
// operations). Folded (walls): r^_even = s Qe and r^_odd = d Qo from the sums s_i = r_i + r_{n-1-i}
// and differences d_i = r_i - r_{n-1-i} (the middle r_i joins the sums for odd n); back, E =
// z^_even Qe^T and O = z^_odd Qo^T give z_i = E_i + O_i and z_{n-1-i} = E_i - O_i (the middle z_i =
// E_i).
void GasPressureSystem::ApplySeparable(const Eigen::VectorXd& r, Eigen::VectorXd& z) const {
  const auto n = static_cast<std::size_t>(grid_.nx);
  const auto ny = static_cast<std::size_t>(grid_.ny);
  const std::size_t np = sep_width_;
  double* hat = sep_hat_.data();
  const std::size_t half = (n + 1) / 2;
  const std::size_t hd = n / 2;
  const std::size_t nep = SeparableWidth(half);  // ne = half even modes
  const std::size_t nop = SeparableWidth(hd);    // no = hd odd modes
  if (sep_fold_) {
    const double* rr = r.data();
    double* sum = sep_sum_.data();
    double* diff = sep_diff_.data();
    for (std::size_t j = 0; j < ny; ++j) {
      const double* row = rr + j * n;
      double* sr = sum + j * half;
      double* dr = diff + j * hd;
#pragma omp simd
      for (std::size_t i = 0; i < hd; ++i) {
        sr[i] = row[i] + row[n - 1 - i];
        dr[i] = row[i] - row[n - 1 - i];
      }
      if (half > hd) sr[hd] = row[hd];
    }
    RowsTimesMatrix(sum, half, qe_.data(), half, nep, ny, hat, np);
    RowsTimesMatrix(diff, hd, qo_.data(), hd, nop, ny, hat + nep, np);
  } else {
    RowsTimesMatrix(r.data(), n, q_.data(), n, np, ny, hat, np);
  }
  // Forward elimination, then back substitution, each over all modes of a row.
  for (std::size_t j = 1; j < ny; ++j) {
    double* h = hat + j * np;
    const double* hp = hat + (j - 1) * np;
    const double* m = sep_m_.data() + j * np;
#pragma omp simd
    for (std::size_t k = 0; k < np; ++k) h[k] -= m[k] * hp[k];
  }
  {
    double* h = hat + (ny - 1) * np;
    const double* inv_w = sep_inv_w_.data() + (ny - 1) * np;
#pragma omp simd
    for (std::size_t k = 0; k < np; ++k) h[k] *= inv_w[k];
  }
  for (std::size_t j = ny - 1; j-- > 0;) {
    double* h = hat + j * np;
    const double* hn = hat + (j + 1) * np;
    const double* inv_w = sep_inv_w_.data() + j * np;
    const double off = sep_off_[j];
#pragma omp simd
    for (std::size_t k = 0; k < np; ++k) h[k] = (h[k] - off * hn[k]) * inv_w[k];
  }
  double* out = sep_out_.data();
  double* zz = z.data();
  if (sep_fold_) {
    const std::size_t hp = SeparableWidth(half);
    const std::size_t hdp = SeparableWidth(hd);
    double* odd = sep_out_odd_.data();
    RowsTimesMatrix(hat, np, qet_.data(), half, hp, ny, out, hp);
    RowsTimesMatrix(hat + nep, np, qot_.data(), hd, hdp, ny, odd, hdp);
    for (std::size_t j = 0; j < ny; ++j) {
      const double* e = out + j * hp;
      const double* o = odd + j * hdp;
      double* zr = zz + j * n;
#pragma omp simd
      for (std::size_t i = 0; i < hd; ++i) {
        zr[i] = e[i] + o[i];
        zr[n - 1 - i] = e[i] - o[i];
      }
      if (half > hd) zr[hd] = e[hd];
    }
    return;
  }
  const std::size_t nq = SeparableWidth(n);
  RowsTimesMatrix(hat, np, qt_.data(), n, nq, ny, out, nq);
  for (std::size_t j = 0; j < ny; ++j) std::copy_n(out + j * nq, n, zz + j * n);
}

PressureSolveStats GasPressureSystem::Solve(const Eigen::VectorXd& b, Eigen::VectorXd& p,
                                            double target_residual) {
  PressureSolveStats s;
  const double bn = std::sqrt(Dot(b, b));
  // Eigen's CG stops on ||r||_2 < tol ||b||_2 (which bounds ||r||_inf) with its recursively
  // updated residual, which drifts from the true one by round-off: aim a decade below the target.
  const double tol = bn > 0 ? std::clamp(0.1 * target_residual / bn, 1e-16, 1.0) : 1.0;
  switch (method_) {
    case PressureMethod::kLdlt:
      s.solver_ok = ldlt_.info() == Eigen::Success;
      if (s.solver_ok) p = ldlt_.solve(b);
      s.iterations = 1;
      break;
    case PressureMethod::kCgIncompleteCholesky:
      s.solver_ok = cg_ic_.info() != Eigen::InvalidInput;
      if (s.solver_ok) {
        cg_ic_.setTolerance(tol);
        p = cg_ic_.solveWithGuess(b, p);
        s.iterations = static_cast<int>(cg_ic_.iterations());
      }
      break;
    case PressureMethod::kCgDiagonal:
      cg_diag_.setTolerance(tol);
      p = cg_diag_.solveWithGuess(b, p);
      s.iterations = static_cast<int>(cg_diag_.iterations());
      break;
    case PressureMethod::kCgLaggedLdlt:
      SolveLaggedLdlt(b, p, target_residual, s);
      break;
    case PressureMethod::kCgSeparable:
      s.iterations = Pcg(
          b, p, 0.1 * target_residual,
          [this](const Eigen::VectorXd& x, Eigen::VectorXd& y) { StencilProduct(x, y); },
          [this](const Eigen::VectorXd& r, Eigen::VectorXd& z) { ApplySeparable(r, z); });
      break;
    case PressureMethod::kCgMultigrid:
      s.iterations = Pcg(
          b, p, 0.1 * target_residual,
          [this](const Eigen::VectorXd& x, Eigen::VectorXd& y) { StencilProduct(x, y); },
          [this](const Eigen::VectorXd& r, Eigen::VectorXd& z) {
            multigrid_.Apply(r.data(), z.data());
          });
      break;
  }
  s.refactorized = just_factorized_;
  just_factorized_ = false;
  TrueResidual(b, p, bn, s);
  return s;
}

// kCgLaggedLdlt: PCG preconditioned by the lagged factorisation, refactorised first when the
// amortised rule (header) asked for it after the last solve.
void GasPressureSystem::SolveLaggedLdlt(const Eigen::VectorXd& b, Eigen::VectorXd& p,
                                        double target_residual, PressureSolveStats& s) {
  if (refactor_next_ || !pattern_analyzed_) {
    Factorize();
    refactor_next_ = false;
  }
  s.solver_ok = ldlt_.info() == Eigen::Success;
  if (!s.solver_ok) return;
  s.iterations = Pcg(
      b, p, 0.1 * target_residual,
      [this](const Eigen::VectorXd& x, Eigen::VectorXd& y) { y = a_ * x; },
      [this](const Eigen::VectorXd& r, Eigen::VectorXd& z) { z = ldlt_.solve(r); });
  // The amortised rule (header): iterations beyond one are the lagged factor's cost.
  if (just_factorized_) stale_iterations_ = 0;
  stale_iterations_ += std::max(0, s.iterations - 1);
  refactor_next_ =
      stale_iterations_ >= kFactorizationCostIterations || s.iterations > kLaggedRefactorIterations;
}

// s.residual_norm = ||A p - b||_inf and s.relative_residual = ||A p - b||_2 / ||b||_2 (bn),
// infinite when the solver failed.
void GasPressureSystem::TrueResidual(const Eigen::VectorXd& b, const Eigen::VectorXd& p, double bn,
                                     PressureSolveStats& s) const {
  if (!s.solver_ok) {
    s.residual_norm = s.relative_residual = INFINITY;
    return;
  }
  Eigen::VectorXd r(b.size());
  if (Matrixless()) {
    StencilProduct(p, r);
  } else {
    r = a_ * p;
  }
  r -= b;
  s.residual_norm = r.lpNorm<Eigen::Infinity>();
  s.relative_residual = bn > 0 ? std::sqrt(Dot(r, r)) / bn : 0.0;
}

}  // namespace riser::solver
