#include "solver/pressure_multigrid.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace riser::solver {

namespace {

std::size_t Cells(int nx, int ny) {
  return static_cast<std::size_t>(nx) * static_cast<std::size_t>(ny);
}

}  // namespace

void PressureMultigrid::Build(int nx, int ny, const double* face_x, const double* face_y,
                              const double* diag) {
  if (nx < 1 || ny < 1) {
    throw std::invalid_argument("PressureMultigrid: grid of " + std::to_string(nx) + " x " +
                                std::to_string(ny) + " cells");
  }
  const std::size_t n = Cells(nx, ny);
  // The hierarchy's shapes depend on the grid only: a rebuild for new coefficients reuses the
  // storage.
  if (levels_.empty() || levels_.front().nx != nx || levels_.front().ny != ny) {
    levels_.clear();
    levels_.emplace_back();
    levels_.back().nx = nx;
    levels_.back().ny = ny;
    while (Cells(levels_.back().nx, levels_.back().ny) > kCoarsestCells) {
      const Level& f = levels_.back();
      Level c;
      c.nx = (f.nx + 1) / 2;
      c.ny = (f.ny + 1) / 2;
      levels_.push_back(std::move(c));
    }
    for (std::size_t k = 0; k + 1 < levels_.size(); ++k) {
      Level& l = levels_[k];
      Interpolation1D(l.nx, false, l.ix0, l.ix1, l.wx0, l.wx1);
      Interpolation1D(l.ny, true, l.iy0, l.iy1, l.wy0, l.wy1);
      RestrictionTaps(l.nx, l.ix0, l.ix1, l.wx0, l.wx1, l.gxi, l.gx);
      RestrictionTaps(l.ny, l.iy0, l.iy1, l.wy0, l.wy1, l.gyi, l.gy);
      l.t.assign(Cells((l.nx + 1) / 2, l.ny), 0.0);
    }
    for (Level& l : levels_) {
      const std::size_t cells = Cells(l.nx, l.ny);
      l.b.assign(cells, 0.0);
      l.x.assign(cells, 0.0);
      l.r.assign(cells, 0.0);
    }
    zeros_.assign(static_cast<std::size_t>(nx), 0.0);
  }
  Level& fine = levels_.front();
  fine.fx.assign(face_x, face_x + n);
  fine.fy.assign(face_y, face_y + n);
  fine.d.assign(diag, diag + n);
  for (std::size_t k = 1; k < levels_.size(); ++k) Coarsen(levels_[k - 1], levels_[k]);
  for (std::size_t k = 0; k + 1 < levels_.size(); ++k) BuildLineFactors(levels_[k]);
  FactorCoarsest();
}

// Thomas' elimination of each row's tridiagonal system (diagonal d, off-diagonals -fx): w_0 = d_0,
// m_i = -fx_{i-1} / w_{i-1}, w_i = d_i + m_i fx_{i-1}. The rows are diagonally dominant (d_c holds
// the x-faces' coefficients plus positive y-face and outlet terms), so every pivot is positive.
void PressureMultigrid::BuildLineFactors(Level& l) const {
  const std::size_t n = Cells(l.nx, l.ny);
  // Every entry read is written below (m_0 and the last u of a row are never read): resizing to
  // the same size on a rebuild writes nothing.
  l.m.resize(n);
  l.inv_w.resize(n);
  l.u.resize(n);
  const auto nx = static_cast<std::size_t>(l.nx);
  for (std::size_t row = 0; row < n; row += nx) {
    double w = l.d[row];
    l.inv_w[row] = 1.0 / w;
    for (std::size_t i = 1; i < nx; ++i) {
      const double f = l.fx[row + i - 1];
      const double m = -f * l.inv_w[row + i - 1];
      w = l.d[row + i] + m * f;
      l.m[row + i] = m;
      l.inv_w[row + i] = 1.0 / w;
    }
    for (std::size_t i = 0; i + 1 < nx; ++i) l.u[row + i] = l.fx[row + i] * l.inv_w[row + i];
  }
}

// A_c = (1/2) Pc^T A Pc (header): a coarse face's coefficient is half the sum of the fine faces it
// spans; a coarse cell's diagonal is half the sum of its fine cells' diagonals less twice the
// coefficients of the faces inside the aggregate (each such face adds k to the two diagonals and
// -k to the two couplings of the summed rows).
void PressureMultigrid::Coarsen(const Level& f, Level& c) {
  const std::size_t n = Cells(c.nx, c.ny);
  c.fx.assign(n, 0.0);
  c.fy.assign(n, 0.0);
  c.d.assign(n, 0.0);
  const auto fnx = static_cast<std::size_t>(f.nx);
  const auto cnx = static_cast<std::size_t>(c.nx);
  for (int j = 0; j < f.ny; ++j) {
    const bool top_of_aggregate = j % 2 == 1 || j + 1 == f.ny;
    for (int i = 0; i < f.nx; ++i) {
      const bool right_of_aggregate = i % 2 == 1 || i + 1 == f.nx;
      const std::size_t fc = static_cast<std::size_t>(j) * fnx + static_cast<std::size_t>(i);
      const std::size_t cc =
          static_cast<std::size_t>(j / 2) * cnx + static_cast<std::size_t>(i / 2);
      double d = f.d[fc];
      if (right_of_aggregate) {
        c.fx[cc] += f.fx[fc];  // 0 at the east wall
      } else {
        d -= 2.0 * f.fx[fc];
      }
      if (top_of_aggregate) {
        c.fy[cc] += f.fy[fc];  // 0 in the top row (the outlet term is in d)
      } else {
        d -= 2.0 * f.fy[fc];
      }
      c.d[cc] += d;
    }
  }
  for (std::size_t k = 0; k < n; ++k) {
    c.fx[k] *= 0.5;
    c.fy[k] *= 0.5;
    c.d[k] *= 0.5;
  }
}

// Aggregate I holds fine cells 2I and 2I + 1 (the last only 2I when n is odd); its centre is at
// fine position 2I + 1/2 (2I for a single cell). Fine cell i takes the linear interpolation between
// the centre of its own aggregate and the nearest centre on its side: 3/4 and 1/4 between full
// aggregates, 2/3 and 1/3 next to a single last one, 1 on its own aggregate where the side is a
// no-flux wall or the centres coincide; next to the Dirichlet face (value 0 half a fine cell past
// the last fine centre) the weight is the distance ratio to that face, 1/2.
void PressureMultigrid::Interpolation1D(int n, bool dirichlet_high, std::vector<int>& c0,
                                        std::vector<int>& c1, std::vector<double>& w0,
                                        std::vector<double>& w1) {
  const int nc = (n + 1) / 2;
  const auto centre = [n](int a) { return 2 * a + 1 < n ? 2.0 * a + 0.5 : 2.0 * a; };
  c0.assign(static_cast<std::size_t>(n), 0);
  c1.assign(static_cast<std::size_t>(n), 0);
  w0.assign(static_cast<std::size_t>(n), 0.0);
  w1.assign(static_cast<std::size_t>(n), 0.0);
  for (int i = 0; i < n; ++i) {
    const auto si = static_cast<std::size_t>(i);
    const int a = i / 2;
    const double xa = centre(a);
    c0[si] = c1[si] = a;
    if (xa == i) {
      w0[si] = 1.0;
      continue;
    }
    const int b = i < xa ? a - 1 : a + 1;  // the neighbour aggregate on the fine cell's side
    if (b >= 0 && b < nc) {
      const double xb = centre(b);
      c1[si] = b;
      w0[si] = (xb - i) / (xb - xa);
      w1[si] = (i - xa) / (xb - xa);
    } else if (b == nc && dirichlet_high) {
      const double face = n - 0.5;  // the outlet face, in fine positions
      w0[si] = (face - i) / (face - xa);
    } else {
      w0[si] = 1.0;
    }
  }
}

// The coarsest operator as a dense matrix, factored A = L L^T (plain loops in a fixed order).
void PressureMultigrid::FactorCoarsest() {
  const Level& l = levels_.back();
  const std::size_t n = Cells(l.nx, l.ny);
  const auto nx = static_cast<std::size_t>(l.nx);
  std::vector<double>& a = chol_;
  a.assign(n * n, 0.0);
  for (std::size_t c = 0; c < n; ++c) {
    a[c * n + c] = l.d[c];
    if ((c % nx) + 1 < nx) a[(c + 1) * n + c] = a[c * n + c + 1] = -l.fx[c];
    if (c + nx < n) a[(c + nx) * n + c] = a[c * n + c + nx] = -l.fy[c];
  }
  for (std::size_t k = 0; k < n; ++k) {
    double s = a[k * n + k];
    for (std::size_t p = 0; p < k; ++p) s -= a[k * n + p] * a[k * n + p];
    if (!(s > 0)) {
      throw std::runtime_error(
          "PressureMultigrid: coarsest operator not positive definite (pivot " + std::to_string(s) +
          " at " + std::to_string(k) + ")");
    }
    const double lkk = std::sqrt(s);
    a[k * n + k] = lkk;
    for (std::size_t i = k + 1; i < n; ++i) {
      double t = a[i * n + k];
      for (std::size_t p = 0; p < k; ++p) t -= a[i * n + p] * a[k * n + p];
      a[i * n + k] = t / lkk;
    }
  }
}

void PressureMultigrid::SolveCoarsest(const Level& l) const {
  const std::size_t n = Cells(l.nx, l.ny);
  const double* a = chol_.data();
  double* x = l.x.data();
  for (std::size_t i = 0; i < n; ++i) {
    double s = l.b[i];
    for (std::size_t p = 0; p < i; ++p) s -= a[i * n + p] * x[p];
    x[i] = s / a[i * n + i];
  }
  for (std::size_t i = n; i-- > 0;) {
    double s = x[i];
    for (std::size_t p = i + 1; p < n; ++p) s -= a[p * n + i] * x[p];
    x[i] = s / a[i * n + i];
  }
}

namespace {

// Thomas' elimination of kRows independent rows at once, starting at the cell offsets row[r]: x
// holds the right-hand sides on entry and the solutions on exit. Forward: y_0 = d_0,
// y_i = d_i - m_i y_{i-1}, stored as z_i = y_i / w_i; back: x_i = z_i + u_i x_{i+1} with
// u_i = fx_i / w_i. The eliminations are interleaved (kRows dependency chains in flight instead of
// one), and the carried values stay in registers; each row's operations and their order are those
// of the row solved alone.
template <int kRows>
void SolveLines(const std::size_t* row, std::size_t nx, double* x, const double* m,
                const double* inv_w, const double* u) {
  double c[kRows];
#pragma GCC unroll 8
  for (int r = 0; r < kRows; ++r) {
    c[r] = x[row[r]];
    x[row[r]] = c[r] * inv_w[row[r]];
  }
  for (std::size_t i = 1; i < nx; ++i) {
#pragma GCC unroll 8
    for (int r = 0; r < kRows; ++r) {
      const std::size_t k = row[r] + i;
      c[r] = x[k] - m[k] * c[r];
      x[k] = c[r] * inv_w[k];
    }
  }
#pragma GCC unroll 8
  for (int r = 0; r < kRows; ++r) c[r] = x[row[r] + nx - 1];
  for (std::size_t i = nx - 1; i-- > 0;) {
#pragma GCC unroll 8
    for (int r = 0; r < kRows; ++r) {
      const std::size_t k = row[r] + i;
      c[r] = x[k] + u[k] * c[r];
      x[k] = c[r];
    }
  }
}

}  // namespace

// One zebra line Gauss-Seidel sweep: the rows of one parity (first_parity), then those of the
// other, each row's tridiagonal system in x solved with its y-neighbours' current values on the
// right-hand side. The rows of one parity are independent of each other, so they are solved
// kLineGroup at a time (SolveLines).
void PressureMultigrid::SmoothRows(const Level& l, int first_parity) const {
  const auto nx = static_cast<std::size_t>(l.nx);
  const auto ny = static_cast<std::size_t>(l.ny);
  double* x = l.x.data();
  const double* b = l.b.data();
  const double* fy = l.fy.data();
  const auto rhs = [&](std::size_t j) {
    const std::size_t row = j * nx;
    double* xr = x + row;
    const double* br = b + row;
    if (j > 0 && j + 1 < ny) {
      const double* fs = fy + row - nx;
      const double* fn = fy + row;
      const double* xs = x + row - nx;
      const double* xn = x + row + nx;
      for (std::size_t i = 0; i < nx; ++i) xr[i] = br[i] + fs[i] * xs[i] + fn[i] * xn[i];
    } else {
      for (std::size_t i = 0; i < nx; ++i) {
        double s = br[i];
        if (j > 0) s += fy[row - nx + i] * x[row - nx + i];
        if (j + 1 < ny) s += fy[row + i] * x[row + nx + i];
        xr[i] = s;
      }
    }
  };
  constexpr std::size_t kGroup = 8;
  for (int pass = 0; pass < 2; ++pass) {
    std::size_t j = static_cast<std::size_t>((first_parity + pass) % 2);
    for (; j + 2 * (kGroup - 1) < ny; j += 2 * kGroup) {
      std::size_t rows[kGroup];
      for (std::size_t k = 0; k < kGroup; ++k) {
        rhs(j + 2 * k);
        rows[k] = (j + 2 * k) * nx;
      }
      SolveLines<kGroup>(rows, nx, x, l.m.data(), l.inv_w.data(), l.u.data());
    }
    for (; j < ny; j += 2) {
      rhs(j);
      const std::size_t row = j * nx;
      SolveLines<1>(&row, nx, x, l.m.data(), l.inv_w.data(), l.u.data());
    }
  }
}

// l.r = l.b - A l.x, row by row: the interior cells of a row in one vectorisable loop, the first
// and last after it; at the bottom and top rows the absent neighbour row is a row of zeros with
// zero coefficients.
void PressureMultigrid::Residual(const Level& l) const {
  const auto nx = static_cast<std::size_t>(l.nx);
  const auto ny = static_cast<std::size_t>(l.ny);
  const double* x = l.x.data();
  const double* zero = zeros_.data();
  for (std::size_t j = 0; j < ny; ++j) {
    const std::size_t row = j * nx;
    const double* xr = x + row;
    const double* xs = j > 0 ? x + row - nx : zero;
    const double* xn = j + 1 < ny ? x + row + nx : zero;
    const double* fs = j > 0 ? l.fy.data() + row - nx : zero;
    const double* fn = l.fy.data() + row;  // 0 in the top row
    const double* fr = l.fx.data() + row;
    const double* dr = l.d.data() + row;
    const double* br = l.b.data() + row;
    double* rr = l.r.data() + row;
    for (std::size_t i = 1; i + 1 < nx; ++i) {
      rr[i] = br[i] - dr[i] * xr[i] + fr[i] * xr[i + 1] + fr[i - 1] * xr[i - 1] + fn[i] * xn[i] +
              fs[i] * xs[i];
    }
    for (const std::size_t i : {std::size_t{0}, nx - 1}) {
      double s = br[i] - dr[i] * xr[i];
      if (i + 1 < nx) s += fr[i] * xr[i + 1];
      if (i > 0) s += fr[i - 1] * xr[i - 1];
      rr[i] = s + fn[i] * xn[i] + fs[i] * xs[i];
      if (nx == 1) break;
    }
  }
}

// R = P^T, applied as a gather in x (four taps per coarse column), then in y (four taps per coarse
// row): c.b = R l.r.
void PressureMultigrid::Restrict(const Level& l, const Level& c) {
  const auto fnx = static_cast<std::size_t>(l.nx);
  const auto cnx = static_cast<std::size_t>(c.nx);
  const auto fny = static_cast<std::size_t>(l.ny);
  double* t = l.t.data();  // fine rows x coarse columns
  for (std::size_t j = 0; j < fny; ++j) {
    const double* r = l.r.data() + j * fnx;
    double* tj = t + j * cnx;
    for (std::size_t ci = 0; ci < cnx; ++ci) {
      const std::size_t k = 4 * ci;
      tj[ci] = l.gx[k] * r[l.gxi[k]] + l.gx[k + 1] * r[l.gxi[k + 1]] +
               l.gx[k + 2] * r[l.gxi[k + 2]] + l.gx[k + 3] * r[l.gxi[k + 3]];
    }
  }
  for (std::size_t cj = 0; cj < static_cast<std::size_t>(c.ny); ++cj) {
    const std::size_t k = 4 * cj;
    const double* t0 = t + l.gyi[k] * cnx;
    const double* t1 = t + l.gyi[k + 1] * cnx;
    const double* t2 = t + l.gyi[k + 2] * cnx;
    const double* t3 = t + l.gyi[k + 3] * cnx;
    const double g0 = l.gy[k], g1 = l.gy[k + 1], g2 = l.gy[k + 2], g3 = l.gy[k + 3];
    double* out = c.b.data() + cj * cnx;
    for (std::size_t ci = 0; ci < cnx; ++ci) {
      out[ci] = g0 * t0[ci] + g1 * t1[ci] + g2 * t2[ci] + g3 * t3[ci];
    }
  }
}

// l.x += P c.x: per fine row the interpolation in y of its two coarse rows, then in x.
void PressureMultigrid::Prolong(const Level& c, const Level& l) {
  const auto fnx = static_cast<std::size_t>(l.nx);
  const auto cnx = static_cast<std::size_t>(c.nx);
  double* u = l.t.data();  // one coarse-width row of scratch
  for (std::size_t j = 0; j < static_cast<std::size_t>(l.ny); ++j) {
    const double* x0 = c.x.data() + static_cast<std::size_t>(l.iy0[j]) * cnx;
    const double* x1 = c.x.data() + static_cast<std::size_t>(l.iy1[j]) * cnx;
    const double w0 = l.wy0[j], w1 = l.wy1[j];
    for (std::size_t ci = 0; ci < cnx; ++ci) u[ci] = w0 * x0[ci] + w1 * x1[ci];
    double* xj = l.x.data() + j * fnx;
    for (std::size_t i = 0; i < fnx; ++i) {
      xj[i] += l.wx0[i] * u[static_cast<std::size_t>(l.ix0[i])] +
               l.wx1[i] * u[static_cast<std::size_t>(l.ix1[i])];
    }
  }
}

// The taps of R = P^T for coarse index a: the fine cells 2a - 1 .. 2a + 2 (clamped into range,
// weight 0 where a fine cell does not interpolate from a) with P's weights.
void PressureMultigrid::RestrictionTaps(int n, const std::vector<int>& c0,
                                        const std::vector<int>& c1, const std::vector<double>& w0,
                                        const std::vector<double>& w1,
                                        std::vector<std::size_t>& idx, std::vector<double>& w) {
  const int nc = (n + 1) / 2;
  idx.assign(4 * static_cast<std::size_t>(nc), 0);
  w.assign(4 * static_cast<std::size_t>(nc), 0.0);
  for (int a = 0; a < nc; ++a) {
    for (int k = 0; k < 4; ++k) {
      const int i = 2 * a - 1 + k;
      const std::size_t slot = 4 * static_cast<std::size_t>(a) + static_cast<std::size_t>(k);
      if (i < 0 || i >= n) continue;
      const auto si = static_cast<std::size_t>(i);
      idx[slot] = si;
      w[slot] = (c0[si] == a ? w0[si] : 0.0) + (c1[si] == a && c1[si] != c0[si] ? w1[si] : 0.0);
    }
  }
}

void PressureMultigrid::Cycle(std::size_t level) const {
  const Level& l = levels_[level];
  if (level + 1 == levels_.size()) {
    SolveCoarsest(l);
    return;
  }
  std::fill(l.x.begin(), l.x.end(), 0.0);
  for (int s = 0; s < kSweeps; ++s) SmoothRows(l, 0);
  Residual(l);
  const Level& c = levels_[level + 1];
  Restrict(l, c);
  Cycle(level + 1);
  Prolong(c, l);
  for (int s = 0; s < kSweeps; ++s) SmoothRows(l, 1);
}

void PressureMultigrid::Apply(const double* r, double* z) const {
  const Level& l = levels_.front();
  std::copy_n(r, l.b.size(), l.b.begin());
  Cycle(0);
  std::copy(l.x.begin(), l.x.end(), z);
}

}  // namespace riser::solver
