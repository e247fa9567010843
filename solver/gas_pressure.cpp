#include "solver/gas_pressure.h"

#include <algorithm>
#include <cmath>

namespace riser::solver {

GasPressureSystem::GasPressureSystem(const Grid& grid, bool periodic_x, bool periodic_y,
                                     PressureMethod method, int max_iterations)
    : grid_(grid),
      periodic_x_(periodic_x),
      periodic_y_(periodic_y),
      method_(method),
      max_iterations_(max_iterations) {}

GasPressureSystem::~GasPressureSystem() = default;

bool GasPressureSystem::SetVoidFraction(const std::vector<double>& eps_g) {
  if (eps_g == eps_assembled_) return false;
  Assemble(eps_g);
  eps_assembled_ = eps_g;
  return true;
}

void GasPressureSystem::Assemble(const std::vector<double>& eps_g) {
  const int nx = grid_.nx;
  const int ny = grid_.ny;
  const double idx2 = 1.0 / (grid_.dx() * grid_.dx());
  const double idy2 = 1.0 / (grid_.dy() * grid_.dy());
  const auto n = static_cast<Eigen::Index>(grid_.cells());
  std::vector<Eigen::Triplet<double>>& t = triplets_;
  t.clear();
  t.reserve(static_cast<std::size_t>(n) * 5);
  std::vector<double>& diag = diag_;
  diag.assign(static_cast<std::size_t>(n), 0.0);
  auto eps = [&](int i, int j) { return eps_g[grid_.cell(i, j)]; };
  // Each interior (or periodic) face couples its two cells once: a symmetric assembly by faces.
  auto couple = [&](std::size_t a, std::size_t b, double c) {
    t.emplace_back(static_cast<Eigen::Index>(a), static_cast<Eigen::Index>(b), -c);
    t.emplace_back(static_cast<Eigen::Index>(b), static_cast<Eigen::Index>(a), -c);
    diag[a] += c;
    diag[b] += c;
  };
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      // x-face at the right of cell (i, j).
      if (i + 1 < nx) {
        couple(grid_.cell(i, j), grid_.cell(i + 1, j), 0.5 * (eps(i, j) + eps(i + 1, j)) * idx2);
      } else if (periodic_x_ && nx > 1) {
        couple(grid_.cell(i, j), grid_.cell(0, j), 0.5 * (eps(i, j) + eps(0, j)) * idx2);
      }
      // y-face above cell (i, j).
      if (j + 1 < ny) {
        couple(grid_.cell(i, j), grid_.cell(i, j + 1), 0.5 * (eps(i, j) + eps(i, j + 1)) * idy2);
      } else if (periodic_y_ && ny > 1) {
        couple(grid_.cell(i, j), grid_.cell(i, 0), 0.5 * (eps(i, j) + eps(i, 0)) * idy2);
      } else if (!periodic_y_) {
        diag[grid_.cell(i, j)] += 2.0 * eps(i, j) * idy2;
      }
    }
  }
  if (periodic_y_) diag[0] += eps_g[0] * (idx2 + idy2);  // pins p_00 = 0 (see header)
  for (Eigen::Index k = 0; k < n; ++k) t.emplace_back(k, k, diag[static_cast<std::size_t>(k)]);
  if (value_slot_.size() == t.size()) {
    // The pattern depends on the grid only: after the first assembly the triplets (the same list
    // in the same order) go straight to their slots in A's value array, summed in triplet order
    // as setFromTriplets sums duplicates, so A has the same bits without the sort.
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

  switch (method_) {
    case PressureMethod::kLdlt:
      Factorize();
      break;
    case PressureMethod::kCgLaggedLdlt:
      break;  // refactorised in Solve only when the lagged factor no longer preconditions well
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
  eps_factorized_ = eps_assembled_;
}

PressureSystemState GasPressureSystem::State() const {
  return {eps_assembled_, eps_factorized_, refactor_next_, just_factorized_, stale_iterations_};
}

void GasPressureSystem::Restore(const PressureSystemState& s) {
  if (method_ == PressureMethod::kCgLaggedLdlt && !s.eps_factorized.empty()) {
    // The lagged preconditioner is the factorisation of an older operator: rebuild that one first.
    eps_assembled_ = s.eps_factorized;
    Assemble(s.eps_factorized);
    Factorize();
  }
  if (!s.eps_assembled.empty()) {
    eps_assembled_ = s.eps_assembled;
    Assemble(s.eps_assembled);
  }
  refactor_next_ = s.refactor_next;
  just_factorized_ = s.just_factorized;
  stale_iterations_ = s.stale_iterations;
}

// Preconditioned CG with M^-1 = the lagged LDLT solve. Stops on the max-norm of the recursive
// residual, then checks the true residual and restarts from it if round-off made them drift.
int GasPressureSystem::LaggedCg(const Eigen::VectorXd& b, Eigen::VectorXd& x,
                                double target_residual) {
  int it = 0;
  for (int restart = 0; restart < 3; ++restart) {
    Eigen::VectorXd r = b - a_ * x;
    if (r.lpNorm<Eigen::Infinity>() < target_residual) return it;
    Eigen::VectorXd z = ldlt_.solve(r);
    Eigen::VectorXd d = z;
    double rz = r.dot(z);
    while (it < max_iterations_) {
      ++it;
      const Eigen::VectorXd ad = a_ * d;
      const double alpha = rz / d.dot(ad);
      x += alpha * d;
      r -= alpha * ad;
      if (r.lpNorm<Eigen::Infinity>() < target_residual) break;
      z = ldlt_.solve(r);
      const double rz_new = r.dot(z);
      d = z + (rz_new / rz) * d;
      rz = rz_new;
    }
    if (it >= max_iterations_) break;
  }
  return it;
}

PressureSolveStats GasPressureSystem::Solve(const Eigen::VectorXd& b, Eigen::VectorXd& p,
                                            double target_residual) {
  PressureSolveStats s;
  const double bn = b.norm();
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
      if (refactor_next_ || !pattern_analyzed_) {
        Factorize();
        refactor_next_ = false;
      }
      s.solver_ok = ldlt_.info() == Eigen::Success;
      if (s.solver_ok) {
        s.iterations = LaggedCg(b, p, 0.1 * target_residual);
        // The amortised rule (header): iterations beyond one are the lagged factor's cost.
        if (just_factorized_) stale_iterations_ = 0;
        stale_iterations_ += std::max(0, s.iterations - 1);
        refactor_next_ = stale_iterations_ >= kFactorizationCostIterations ||
                         s.iterations > kLaggedRefactorIterations;
      }
      break;
  }
  s.refactorized = just_factorized_;
  just_factorized_ = false;
  if (!s.solver_ok) {
    s.residual_norm = s.relative_residual = INFINITY;
  } else {
    const Eigen::VectorXd r = a_ * p - b;
    s.residual_norm = r.lpNorm<Eigen::Infinity>();
    s.relative_residual = bn > 0 ? r.norm() / bn : 0.0;
  }
  return s;
}

}  // namespace riser::solver
