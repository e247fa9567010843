// Pressure equation of the gas projection with variable face coefficients (Sec. 3.1, Eq. 6-7).
//
// On the MAC grid the projection u^{n+1} = u* - d_f (dt / rho_g) grad p onto
//   D(eps_f u^{n+1}) = -(eps^{n+1} - eps^n) / dt
// gives, per cell c, the symmetric positive (semi-)definite system A p = b with
//   (A p)_c = sum_faces k_f (p_c - p_nb) / h^2            (h = dx or dy, k_f = eps_f d_f),
//   b_c = -(rho / dt) [D(eps_f u*)_c + (eps^{n+1} - eps^n)_c / dt],
// no-flux (wall, inlet) faces contributing nothing and the pressure-outlet face a Dirichlet term
// 2 k_f p_c / dy^2 (p is the gauge pressure p - p_out, zero half a cell above the last centre).
// eps_f is the arithmetic mean of the two cells beside an interior face and the cell's own value at
// the outlet. d_f in (0, 1] is the face's point-implicit drag factor 1 / (1 + dt beta_f / (eps_f
// rho_g)) (gas_solver.h): the caller passes the products k_f (SetFaceCoefficients), or eps_g alone
// for d_f = 1 (SetVoidFraction). Without any Dirichlet face (periodic in y) A is singular with the
// constants as null space; we add delta to A_00. For a compatible right-hand side (zero sum,
// enforced by the caller) the solution of the modified system is exactly the solution of the
// singular one with p_00 = 0: summing all rows of (A + delta e0 e0^T) p = b gives delta p_00 =
// sum b = 0.
#pragma once

#include <Eigen/IterativeLinearSolvers>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <memory>
#include <vector>

#include "solver/grid.h"
#include "solver/pressure_multigrid.h"

namespace riser::solver {

// How the pressure system is solved.
//  kLdlt:            Eigen SimplicialLDLT; factorised only when the coefficients change, else
//                    reused.
//  kCgIncompleteCholesky: conjugate gradients, IncompleteCholesky preconditioner (rebuilt with A).
//  kCgDiagonal:      conjugate gradients, Jacobi preconditioner.
//  kCgLaggedLdlt:    conjugate gradients preconditioned by the LDLT factorisation of an earlier
//                    operator (the coefficients drift little per step); refactorised by the
//                    amortised rule of GasPressureSystem (kFactorizationCostIterations). Exact in
//                    one iteration while the coefficients hold.
//  kCgSeparable:     conjugate gradients preconditioned by the exact inverse of the separable
//                    operator M nearest to A: k_f replaced on every x-face of row j by the row's
//                    mean a_j, on every y-face between rows j and j+1 by that interface's mean
//                    b_{j+1/2}, and at the outlet by the mean of the top row. M keeps the axial
//                    variation of the coefficients (dense bottom, dilute top) and drops only the
//                    lateral one (core-annulus, clusters). M is diagonalised in x by the
//                    eigenvectors Q of the unit 1D Laplacian of the x boundary kind (walls: a
//                    DCT-II basis; periodic: a Fourier one), M = (Q x I) [tridiagonal in y per mode
//                    k] (Q^T x I): one application is two dense nx x nx products on the ny rows and
//                    nx tridiagonal solves of ny unknowns (Schumann and Sweet's fast Poisson
//                    solver, used here as the preconditioner of the variable-coefficient system).
//                    Rebuilt from the coefficients in O(cells) when they change; nothing lags, so
//                    no refactorisation schedule. Needs a Dirichlet face (a pressure outlet):
//                    periodic in y the system is built with kCgLaggedLdlt instead
//                    (GasPressureSystem::method() tells which).
//  kCgMultigrid:     conjugate gradients preconditioned by one geometric multigrid V-cycle on the
//                    MAC grid with the eps-weighted face coefficients (pressure_multigrid.h): 2 x
//                    2 aggregation, x-line Gauss-Seidel smoothing, a dense solve on the coarsest
//                    level. Cost linear in the cell count; rebuilt from the coefficients in
//                    O(cells) when they change. Needs walls in x and a pressure outlet: periodic in
//                    x it falls back to kCgSeparable, periodic in y to kCgLaggedLdlt.
enum class PressureMethod {
  kLdlt,
  kCgIncompleteCholesky,
  kCgDiagonal,
  kCgLaggedLdlt,
  kCgSeparable,
  kCgMultigrid
};

struct PressureSolveStats {
  int iterations = 0;            // CG iterations (1 for the direct solve)
  double residual_norm = 0;      // ||A p - b||_inf, recomputed from the solution [Pa/m^2]
  double relative_residual = 0;  // ||A p - b||_2 / ||b||_2 (0 when b = 0)
  bool solver_ok = true;         // factorisation / preconditioner succeeded
  bool refactorized = false;     // an LDLT factorisation was computed for this solve
};

// What a restart needs to continue with the same bits: the face coefficients the operator was
// built from, those the lagged factorisation was made from (each the x-face array followed by the
// y-face array, 2 x cells values), and the refactorisation flags.
struct PressureSystemState {
  std::vector<double> coeff_assembled;
  std::vector<double> coeff_factorized;  // empty before the first factorisation
  bool refactor_next = true;
  bool just_factorized = false;
  int stale_iterations = 0;  // kCgLaggedLdlt: iterations charged to the lagged factor so far
};

class GasPressureSystem {
 public:
  // kCgLaggedLdlt refactorises by an amortised (rent-or-buy) rule. A solve with the exact factor
  // takes one iteration; every iteration beyond that is charged to the lagged factor's age. Once
  // the charged iterations since the last factorisation reach the cost of a factorisation, counted
  // in iterations, the next solve refactorises: the total is then at most twice that of the best
  // schedule in hindsight, whatever the drift of eps_g. bench_gas
  // (BM_PressureFactorizationInIterations) measures a factorisation at 9.3 iterations on 40 x 150
  // and 12.7 on 80 x 300. The rule counts iterations, not seconds, so the schedule and the bits
  // are the same on every machine.
  static constexpr int kFactorizationCostIterations = 10;
  // ... and a solve needing more than this many iterations refactorises at once.
  static constexpr int kLaggedRefactorIterations = 24;
  // kCgSeparable: modes and columns are padded to a multiple of this (one AVX-512 register, two
  // AVX2 ones), so the dense products run in whole register blocks.
  static constexpr std::size_t kSeparableBlock = 8;
  static constexpr std::size_t SeparableWidth(std::size_t nx) {
    return (nx + kSeparableBlock - 1) / kSeparableBlock * kSeparableBlock;
  }

  // grid fixes the boundary kinds: periodic_x or walls in x; periodic_y or inlet (bottom,
  // Neumann) plus pressure outlet (top, Dirichlet) in y.
  GasPressureSystem(const Grid& grid, bool periodic_x, bool periodic_y, PressureMethod method,
                    int max_iterations);
  ~GasPressureSystem();

  // Rebuilds A from the face coefficients k_f = eps_f d_f when they differ (bit for bit) from the
  // last ones; returns true when A was rebuilt. coeff_x[c] belongs to the x-face right of cell c
  // (the periodic face to column 0 in the last column; ignored there with walls), coeff_y[c] to
  // the y-face above cell c (in the top row the outlet face, or the periodic face to row 0). Both
  // have one value per cell.
  bool SetFaceCoefficients(const std::vector<double>& coeff_x, const std::vector<double>& coeff_y);
  // The same with d_f = 1: k_f = eps_f from eps_g at the cell centres.
  bool SetVoidFraction(const std::vector<double>& eps_g);
  // eps_f of every face in the layout of SetFaceCoefficients (0 where there is no face): the mean
  // of the two cells beside an interior or periodic face, the cell's own eps_g at the outlet.
  void VoidFractionFaceCoefficients(const std::vector<double>& eps_g, std::vector<double>& coeff_x,
                                    std::vector<double>& coeff_y) const;

  // Solves A p = b; p holds the initial guess (used by CG) on entry and the solution on exit.
  // CG iterates until ||A p - b||_inf < target_residual / 10 (absolute, see GasSolver::Project) or
  // max_iterations; the direct solve ignores the target.
  PressureSolveStats Solve(const Eigen::VectorXd& b, Eigen::VectorXd& p, double target_residual);

  bool singular() const { return periodic_y_; }  // no Dirichlet face: b must sum to zero

  PressureSystemState State() const;
  // Rebuilds the operator and the factorisation exactly as they were when State() was taken.
  void Restore(const PressureSystemState& s);
  // The sparse operator A (empty for kCgSeparable and kCgMultigrid, which work on the face
  // coefficients).
  const Eigen::SparseMatrix<double>& matrix() const { return a_; }
  PressureMethod method() const { return method_; }

 private:
  // coeff: coeff_x followed by coeff_y (2 x cells values).
  void Assemble(const std::vector<double>& coeff);
  void AssembleFaces(const std::vector<double>& coeff);  // face_x_, face_y_, diag_, triplets_
  void AssembleFacesWallsOutlet(const double* kx, const double* ky);  // its riser fast path
  void FillMatrix();                                                  // a_ from triplets_ and diag_
  void PrepareSolver();  // the method's factor of the new a_
  void Factorize();
  void SolveLaggedLdlt(const Eigen::VectorXd& b, Eigen::VectorXd& p, double target_residual,
                       PressureSolveStats& s);
  void TrueResidual(const Eigen::VectorXd& b, const Eigen::VectorXd& p, double bn,
                    PressureSolveStats& s) const;
  // Own preconditioned CG with y = product(x) = A x and z = precondition(r); returns the
  // iterations.
  template <class Product, class Precondition>
  int Pcg(const Eigen::VectorXd& b, Eigen::VectorXd& x, double target_residual,
          const Product& product, const Precondition& precondition);
  // y = A x from face_x_, face_y_ and diag_ (kCgSeparable; kCgLaggedLdlt keeps Eigen's product
  // with a_, and its bits).
  void StencilProduct(const Eigen::VectorXd& x, Eigen::VectorXd& y) const;
  // kCgSeparable: the eigenvectors of the unit x Laplacian (once), M's mode-wise tridiagonal
  // factors from the coefficients (per assembly), and z = M^-1 r.
  void BuildSeparableBasis();
  void BuildFoldedSeparableBasis(const Eigen::MatrixXd& vec, const Eigen::VectorXd& values);
  void BuildSeparable(const std::vector<double>& coeff);
  void ApplySeparable(const Eigen::VectorXd& r, Eigen::VectorXd& z) const;
  // The methods that build no sparse A and multiply with StencilProduct.
  bool Matrixless() const {
    return method_ == PressureMethod::kCgSeparable || method_ == PressureMethod::kCgMultigrid;
  }

  Grid grid_;
  bool periodic_x_;
  bool periodic_y_;
  PressureMethod method_;
  int max_iterations_;
  std::vector<double> coeff_assembled_;   // coefficients A was built from (empty before the first)
  std::vector<double> coeff_factorized_;  // those of the A that ldlt_ factorised (empty: none yet)
  std::vector<double> coeff_scratch_;     // SetFaceCoefficients' concatenation
  Eigen::SparseMatrix<double> a_;         // the operator A, both triangles stored
  // Assembly scratch, and the slot in a_'s value array of each triplet (set by the first assembly;
  // the pattern never changes).
  std::vector<Eigen::Triplet<double>> triplets_;
  std::vector<double> diag_;
  // Coefficient k_f / h^2 of the x-face right of each cell and of the y-face above it (0 where
  // there is none; the last column's and row's are the periodic faces when periodic).
  std::vector<double> face_x_, face_y_;
  std::vector<double> stencil_zero_;  // nx zeros: the neighbour row beyond a non-periodic end
  std::vector<std::size_t> value_slot_;
  bool pattern_analyzed_ = false;
  bool just_factorized_ = false;  // ldlt_ was (re)factorised since the last solve
  bool refactor_next_ = true;     // kCgLaggedLdlt: refactorise before the next solve
  int stale_iterations_ = 0;      // kCgLaggedLdlt: iterations charged since the last factorisation
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt_;
  // Natural (grid) ordering: with Eigen's default AMD ordering IC needs three times the iterations.
  using IncompleteCholesky =
      Eigen::IncompleteCholesky<double, Eigen::Lower, Eigen::NaturalOrdering<int>>;
  Eigen::ConjugateGradient<Eigen::SparseMatrix<double>, Eigen::Lower | Eigen::Upper,
                           IncompleteCholesky>
      cg_ic_;
  Eigen::ConjugateGradient<Eigen::SparseMatrix<double>, Eigen::Lower | Eigen::Upper> cg_diag_;
  // kCgSeparable (row-major, rows padded to np = SeparableWidth(nx)): q_[i * np + k] = Q_ik, qt_
  // its transpose, lambda_[s] the eigenvalue of the unit x Laplacian (>= 0) of mode slot s; per row
  // j and slot s the Thomas multipliers sep_m_ and inverse pivots sep_inv_w_ of M's tridiagonal
  // system in y, and the off-diagonal sep_off_[j] = -b_{j+1/2} / dy^2 between rows j and j + 1;
  // scratch rows.
  // With walls in x (nx >= 2) the DCT-II vectors are even or odd about the row's centre,
  // Q_{nx-1-i,k} = (-1)^k Q_ik, and the transforms fold (sep_fold_): the even modes (k = 0, 2, ...)
  // need only the sums r_i + r_{nx-1-i} of the first half of the row, the odd ones the
  // differences, so each product is two half-size ones (half the multiplications). The mode slots
  // of a row of M's systems are then the ne even modes, padded to nep, followed by the no odd
  // ones: qe_ (h x nep, h = ceil(nx / 2) rows i) and qo_ (nx / 2 x nop) for the forward products,
  // qet_ (ne x SeparableWidth(h)) and qot_ (no x SeparableWidth(nx / 2)) for the inverse ones.
  // Otherwise (periodic x: the Fourier pairs have no such parity) the slots are the modes 0..nx-1
  // padded to np, with q_ and qt_. sep_width_ is the slot count of a row, sep_valid_[s] whether
  // slot s holds a mode (padding slots keep m = 0 and 1 / w = 0).
  bool sep_fold_ = false;
  std::size_t sep_width_ = 0;
  std::vector<double> q_, qt_, lambda_;
  std::vector<double> qe_, qo_, qet_, qot_;
  std::vector<char> sep_valid_;
  std::vector<double> sep_m_, sep_inv_w_, sep_off_;
  mutable std::vector<double> sep_hat_, sep_out_, sep_out_odd_, sep_sum_, sep_diff_;
  PressureMultigrid multigrid_;  // kCgMultigrid
};

}  // namespace riser::solver
