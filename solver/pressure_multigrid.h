// Geometric multigrid V-cycle for the pressure operator of GasPressureSystem (gas_pressure.h),
// used as the preconditioner of its conjugate gradients (PressureMethod::kCgMultigrid).
//
// The operator of a level is the 5-point stencil
//   (A x)_c = d_c x_c - fx_c x_e - fx_w x_w - fy_c x_n - fy_s x_s,
// fx_c the coefficient of the x-face right of cell c (0 at the east wall), fy_c that of the y-face
// above it (0 in the top row: the outlet's Dirichlet term is part of d_c), d_c the sum of the
// cell's face coefficients plus that term. On the finest level these are GasPressureSystem's
// face_x_, face_y_ and diag_ (k_f / h^2 of the eps_g-weighted faces), so the cycle sees the same
// variable coefficients as the solve.
//
// Coarsening. A coarse cell is the aggregate of up to 2 x 2 fine cells (the last column or row of
// an odd count stays alone). The coarse operator is A_c = (1/2) Pc^T A Pc with Pc the piecewise
// constant injection: half the sum of the fine face coefficients across each coarse face, the
// diagonal likewise. On a uniform grid with 2 x 2 aggregates this is exactly the operator
// rediscretised on the coarse grid (a coarse face spans two fine faces at twice the distance:
// k/(2h)^2 per unit area, times the four fine cells a coarse row sums), the outlet term included.
// It stays a symmetric positive definite 5-point operator, with the cell aspect ratio of the fine
// grid.
//
// Transfer. Prolongation P is linear interpolation in each direction between aggregate centres
// (3/4 and 1/4 between full aggregates; next to the outlet, towards its Dirichlet value 0),
// restriction R = P^T. Piecewise constant transfers with this coarse operator give a V-cycle whose
// convergence degrades with every level (their orders sum to 2, the order of the operator), 19
// CG iterations at 40 x 150 growing to 28 at 160 x 600 in the test case of
// tests/pressure_multigrid_test.cpp; linear prolongation gives 11 to 13.
//
// Smoothing. Zebra line Gauss-Seidel along x: each row's tridiagonal system in x (the strong
// coupling: the riser's cells are 3.3 times taller than wide, so the x-faces couple 11 times more
// strongly than the y-faces) is solved exactly by Thomas' elimination with the neighbour rows'
// latest values, the even rows then the odd ones before the coarse correction, the odd then the
// even after it. The cycle is therefore a symmetric operator (the post-smoother is the adjoint of
// the pre-smoother, R = P^T, the coarsest solve exact), as CG needs of a preconditioner. The
// coarsest level (at most kCoarsestCells cells) is solved by a dense Cholesky factorisation.
//
// Every loop is plain scalar code in a fixed order: with -ffp-contract=off the cycle has the same
// bits in every build (x86-64, v3, v4) and on any thread count (it runs on one thread).
#pragma once

#include <cstddef>
#include <vector>

namespace riser::solver {

class PressureMultigrid {
 public:
  // The coarsest level: solved directly once it has at most this many cells.
  static constexpr std::size_t kCoarsestCells = 48;
  // Line sweeps before and after each coarse correction.
  static constexpr int kSweeps = 1;

  // Builds the hierarchy from the finest operator (nx x ny cells, walls in x, no periodic face;
  // arrays of nx * ny values, row-major with x fastest). Rebuild whenever the coefficients change.
  void Build(int nx, int ny, const double* face_x, const double* face_y, const double* diag);
  // z = B r, one V-cycle from z = 0 (B is symmetric positive definite).
  void Apply(const double* r, double* z) const;
  std::size_t levels() const { return levels_.size(); }

 private:
  struct Level {
    int nx = 0, ny = 0;
    std::vector<double> fx, fy, d;  // the operator (see the header comment)
    // Per row, Thomas' factors of the line system: multiplier m_i = -fx_{i-1} / w_{i-1} (m_0 = 0),
    // inverse pivot 1 / w_i and back-substitution factor u_i = fx_i / w_i.
    std::vector<double> m, inv_w, u;
    // Scratch of the cycle: right-hand side, iterate, residual.
    mutable std::vector<double> b, x, r;
    // Interpolation from the next coarser level (empty on the coarsest): per fine column i the
    // two coarse columns and their weights, likewise per fine row j.
    std::vector<int> ix0, ix1, iy0, iy1;
    std::vector<double> wx0, wx1, wy0, wy1;
    // R = P^T as taps: per coarse column the four fine columns 2I - 1 .. 2I + 2 and their
    // weights, likewise per coarse row; t: scratch of fine rows x coarse columns.
    std::vector<std::size_t> gxi, gyi;
    std::vector<double> gx, gy;
    mutable std::vector<double> t;
  };
  static void RestrictionTaps(int n, const std::vector<int>& c0, const std::vector<int>& c1,
                              const std::vector<double>& w0, const std::vector<double>& w1,
                              std::vector<std::size_t>& idx, std::vector<double>& w);
  static void Restrict(const Level& l, const Level& c);  // c.b = R l.r
  static void Prolong(const Level& c, const Level& l);   // l.x += P c.x
  // Linear interpolation weights in one direction from the aggregate centres to n fine cells;
  // dirichlet_high: the face past the last cell holds 0 (the outlet), else no flux.
  static void Interpolation1D(int n, bool dirichlet_high, std::vector<int>& c0,
                              std::vector<int>& c1, std::vector<double>& w0,
                              std::vector<double>& w1);
  void BuildLineFactors(Level& l) const;
  static void Coarsen(const Level& f, Level& c);  // c's operator from f's (c.nx, c.ny set)
  void FactorCoarsest();
  void Cycle(std::size_t level) const;                      // levels_[level].x = B levels_[level].b
  void SmoothRows(const Level& l, int first_parity) const;  // one zebra line sweep
  void SolveCoarsest(const Level& l) const;
  void Residual(const Level& l) const;  // l.r = l.b - A l.x

  std::vector<Level> levels_;
  std::vector<double> chol_;   // the coarsest A = L L^T, L row-major (lower triangle)
  std::vector<double> zeros_;  // nx zeros: Residual's absent neighbour row
};

}  // namespace riser::solver
