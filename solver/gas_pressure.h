// Pressure equation of the gas projection with the variable coefficient eps_g (Sec. 3.1, Eq. 6-7).
//
// On the MAC grid the projection u^{n+1} = u* - (dt / rho_g) grad p onto
//   D(eps_f u^{n+1}) = -(eps^{n+1} - eps^n) / dt
// gives, per cell c, the symmetric positive (semi-)definite system A p = b with
//   (A p)_c = sum_faces eps_f (p_c - p_nb) / h^2            (h = dx or dy),
//   b_c = -(rho / dt) [D(eps_f u*)_c + (eps^{n+1} - eps^n)_c / dt],
// no-flux (wall, inlet) faces contributing nothing and the pressure-outlet face a Dirichlet term
// 2 eps_f p_c / dy^2 (p is the gauge pressure p - p_out, zero half a cell above the last centre).
// eps_f is the arithmetic mean of the two cells beside an interior face and the cell's own value at
// the outlet. Without any Dirichlet face (periodic in y) A is singular with the constants as null
// space; we add delta to A_00. For a compatible right-hand side (zero sum, enforced by the caller)
// the solution of the modified system is exactly the solution of the singular one with p_00 = 0:
// summing all rows of (A + delta e0 e0^T) p = b gives delta p_00 = sum b = 0.
#pragma once

#include <Eigen/IterativeLinearSolvers>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <memory>
#include <vector>

#include "solver/grid.h"

namespace riser::solver {

// How the pressure system is solved.
//  kLdlt:            Eigen SimplicialLDLT; factorised only when eps_g changes, else reused.
//  kCgIncompleteCholesky: conjugate gradients, IncompleteCholesky preconditioner (rebuilt with A).
//  kCgDiagonal:      conjugate gradients, Jacobi preconditioner.
//  kCgLaggedLdlt:    conjugate gradients preconditioned by the LDLT factorisation of an earlier
//                    operator (eps_g drifts little per step); refactorised by the amortised rule
//                    of GasPressureSystem (kFactorizationCostIterations). Exact in one iteration
//                    while eps_g holds.
enum class PressureMethod { kLdlt, kCgIncompleteCholesky, kCgDiagonal, kCgLaggedLdlt };

struct PressureSolveStats {
  int iterations = 0;            // CG iterations (1 for the direct solve)
  double residual_norm = 0;      // ||A p - b||_inf, recomputed from the solution [Pa/m^2]
  double relative_residual = 0;  // ||A p - b||_2 / ||b||_2 (0 when b = 0)
  bool solver_ok = true;         // factorisation / preconditioner succeeded
  bool refactorized = false;     // an LDLT factorisation was computed for this solve
};

// What a restart needs to continue with the same bits: the void fraction the operator was built
// from, the one the lagged factorisation was made from, and the refactorisation flags.
struct PressureSystemState {
  std::vector<double> eps_assembled;
  std::vector<double> eps_factorized;  // empty before the first factorisation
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

  // grid fixes the boundary kinds: periodic_x or walls in x; periodic_y or inlet (bottom,
  // Neumann) plus pressure outlet (top, Dirichlet) in y.
  GasPressureSystem(const Grid& grid, bool periodic_x, bool periodic_y, PressureMethod method,
                    int max_iterations);
  ~GasPressureSystem();

  // Rebuilds A from eps_g at cell centres when it differs (bit for bit) from the last one.
  // Returns true when A was rebuilt.
  bool SetVoidFraction(const std::vector<double>& eps_g);

  // Solves A p = b; p holds the initial guess (used by CG) on entry and the solution on exit.
  // CG iterates until ||A p - b||_inf < target_residual / 10 (absolute, see GasSolver::Project) or
  // max_iterations; the direct solve ignores the target.
  PressureSolveStats Solve(const Eigen::VectorXd& b, Eigen::VectorXd& p, double target_residual);

  bool singular() const { return periodic_y_; }  // no Dirichlet face: b must sum to zero

  PressureSystemState State() const;
  // Rebuilds the operator and the factorisation exactly as they were when State() was taken.
  void Restore(const PressureSystemState& s);
  const Eigen::SparseMatrix<double>& matrix() const { return a_; }
  PressureMethod method() const { return method_; }

 private:
  void Assemble(const std::vector<double>& eps_g);
  void Factorize();
  // Own preconditioned CG (the preconditioner is the lagged LDLT); returns the iterations.
  int LaggedCg(const Eigen::VectorXd& b, Eigen::VectorXd& x, double target_residual);

  Grid grid_;
  bool periodic_x_;
  bool periodic_y_;
  PressureMethod method_;
  int max_iterations_;
  std::vector<double> eps_assembled_;   // eps_g that A was built from (empty before the first)
  std::vector<double> eps_factorized_;  // eps_g of the A that ldlt_ factorised (empty: none yet)
  Eigen::SparseMatrix<double> a_;       // the operator A, both triangles stored
  // Assembly scratch, and the slot in a_'s value array of each triplet (set by the first assembly;
  // the pattern never changes).
  std::vector<Eigen::Triplet<double>> triplets_;
  std::vector<double> diag_;
  std::vector<std::size_t> value_slot_;
  bool pattern_analyzed_ = false;
  bool just_factorized_ = false;  // ldlt_ was (re)factorised since the last solve
  bool refactor_next_ = true;     // kCgLaggedLdlt: refactorise before the next solve
  int stale_iterations_ = 0;      // kCgLaggedLdlt: iterations charged since the last factorisation
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt_;
  // Natural (grid) ordering: with Eigen's default AMD ordering IC needed 450 iterations, not 150.
  using IncompleteCholesky =
      Eigen::IncompleteCholesky<double, Eigen::Lower, Eigen::NaturalOrdering<int>>;
  Eigen::ConjugateGradient<Eigen::SparseMatrix<double>, Eigen::Lower | Eigen::Upper,
                           IncompleteCholesky>
      cg_ic_;
  Eigen::ConjugateGradient<Eigen::SparseMatrix<double>, Eigen::Lower | Eigen::Upper> cg_diag_;
};

}  // namespace riser::solver
