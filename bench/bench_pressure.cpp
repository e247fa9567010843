// Wall time of one pressure solve (Sec. 3.1, Eq. 6-7) on the 0.08 m x 1 m riser at 40 x 150,
// 80 x 300 and 160 x 600 cells, setup of the new operator included (eps_g changes every step, so
// every step assembles and prepares a new operator), for riser's GasPressureSystem methods and for
// HYPRE's Struct solvers on the same system, to the same relative residual.
//
// The systems: a sequence of eps_g fields (a smooth axial and lateral drift and four dense blobs,
// eps_g down to about 0.6, moving a fixed fraction of a cell per step, as a CFL-limited step
// would) with the face coefficients k_f = eps_f of GasPressureSystem::VoidFractionFaceCoefficients
// (d_f = 1), and right-hand sides b = -(rho / dt) D(eps_f u*) of face velocities u* that are
// smooth plus random (a fixed random part and a smaller one drawn anew every step): walls in x, a
// uniform inflow at the bottom, the pressure outlet (Dirichlet) at the top, so b sums to anything.
// Every method solves the same steps, from a warm start (its own solution of the previous step)
// or from zero.
//
// The stop criterion of every method is ||A p - b||_2 / ||b||_2 <= kRelativeTolerance. HYPRE
// checks it itself (PFMG and SMG on the true residual of each cycle; PCG with the two-norm and a
// recomputed true residual at the end). GasPressureSystem::Solve stops on ||r||_inf < target / 10;
// target = 10 kRelativeTolerance ||b||_2 / sqrt(cells) guarantees the criterion, as ||r||_2 <=
// sqrt(cells) ||r||_inf, and so converges somewhat further than needed. The counter rel_residual
// is the relative residual actually reached (the worst step), recomputed for every method with
// riser's own sparse operator, so the comparison can be judged.
//
// The HYPRE StructMatrix is a 5-point stencil built from the same face coefficients as riser's
// operator, summed in the same order: stencil_mismatch (the largest difference between its entries
// and those of riser's sparse A) is 0 when both solve the identical system bit for bit.
//
// Counters: cells; iterations (per solve: CG iterations, or V-cycles for PFMG and SMG as solvers);
// solve_ms (per solve, setup included: the benchmark's time, wall clock); cpu_ms (the same in the
// thread's CPU time, less disturbed on a loaded machine); setup_ms and setup_share (assembly
// of the operator, and for HYPRE the vectors and the solver's Setup; kCgLaggedLdlt factorises
// inside Solve, so its factorisations count as solve time); ns_per_cell; rel_residual. The label
// carries a hash of the bits of every solution of the run: equal labels, equal bits.
//
// Run: OMP_NUM_THREADS=1 build/bench/bench_pressure --benchmark_counters_tabular=true
// HYPRE needs MPI: the program is one MPI process of its own (MPI_Init in main, no mpirun), which
// OpenMPI starts as root too; only mpirun as root would need OMPI_ALLOW_RUN_AS_ROOT=1 and
// OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1.
// Every benchmark runs a fixed number of steps (kSteps), so all methods see the same systems.
#include <HYPRE_krylov.h>
#include <HYPRE_struct_ls.h>
#include <HYPRE_utilities.h>
#include <benchmark/benchmark.h>
#include <mpi.h>

#include <Eigen/SparseCore>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <numbers>
#include <string>
#include <vector>

#include "solver/fixed_order_dot.h"
#include "solver/gas_pressure.h"
#include "solver/grid.h"

namespace riser::solver {
namespace {

using Clock = std::chrono::steady_clock;

// CPU time of the calling thread [s]: the solvers here run on it alone (OMP_NUM_THREADS=1).
double ThreadSeconds() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

constexpr double kRelativeTolerance = 1e-10;
constexpr int kMaxIterations = 5000;
constexpr int kWarmupSteps = 2;  // untimed: a warm start and a first lagged factorisation exist
constexpr int kSteps = 24;       // timed steps of every benchmark

// riser's methods measured here, one line each.
struct RiserMethod {
  PressureMethod method;
  const char* name;
};
constexpr RiserMethod kRiserMethods[] = {
    {PressureMethod::kCgSeparable, "cg_separable"},
    {PressureMethod::kCgMultigrid, "cg_multigrid"},
    {PressureMethod::kCgLaggedLdlt, "cg_lagged_ldlt"},
};

enum class HypreMethod { kPfmg, kSmg, kPcgPfmg, kPcgSmg, kPcgDiagonal };
struct HypreMethodInfo {
  HypreMethod method;
  const char* name;
  int max_nx;  // largest grid it runs on
};
// PCG with diagonal scaling needs O(ny) iterations: the two smaller grids only.
constexpr HypreMethodInfo kHypreMethods[] = {
    {HypreMethod::kPfmg, "hypre_pfmg", 1 << 30},
    {HypreMethod::kSmg, "hypre_smg", 1 << 30},
    {HypreMethod::kPcgPfmg, "hypre_pcg_pfmg", 1 << 30},
    {HypreMethod::kPcgSmg, "hypre_pcg_smg", 1 << 30},
    {HypreMethod::kPcgDiagonal, "hypre_pcg_diag", 80},
};

constexpr int kGridNx[] = {40, 80, 160};

Grid RiserGrid(int nx) {
  Grid g;
  g.nx = nx;
  g.ny = nx * 15 / 4;
  g.width_m = 0.08;
  g.height_m = 1.0;
  return g;
}

// A uniform number in [-1, 1) from (key, index, step): splitmix64 of their mix, so any face's
// value of any step comes without a generator's state.
double Noise(std::uint64_t key, std::uint64_t index, std::uint64_t step) {
  std::uint64_t z = key * 0x9E3779B97F4A7C15ull ^ (index << 20) ^ step;
  z += 0x9E3779B97F4A7C15ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  z ^= z >> 31;
  return static_cast<double>(z >> 11) * 0x1.0p-52 - 1.0;
}

// Time of step k in steps of the 40 x 150 grid: the fields move the same fraction of a cell per
// step on every grid, as they do under a CFL-limited step.
double StepTime(const Grid& g, int k) { return k * 40.0 / g.nx; }

// eps_g at time t: dense bottom, dilute top, a denser annulus at the walls, a travelling wave, and
// four dense blobs (clusters, taller than wide) rising or falling and swaying, eps_g about 0.6 at
// their centres.
void FillEps(const Grid& g, double t, std::vector<double>& eps) {
  struct Blob {
    double y0, rise, phase;  // start height / H, rise per unit of t [m], lateral phase
  };
  static constexpr Blob kBlobs[] = {
      {0.15, 0.0020, 0.0}, {0.40, -0.0015, 1.7}, {0.62, 0.0025, 3.1}, {0.85, -0.0010, 4.4}};
  constexpr double kSigmaX = 0.006, kSigmaY = 0.02, kDepth = 0.3;
  const double w = g.width_m, h = g.height_m;
  eps.assign(g.cells(), 0.0);
  for (int j = 0; j < g.ny; ++j) {
    for (int i = 0; i < g.nx; ++i) {
      const double x = g.xc(i), y = g.yc(j);
      const double xs = x / w, ys = y / h, wall = (2 * xs - 1) * (2 * xs - 1);
      double e = 0.90 + 0.06 * ys - 0.04 * wall * wall +
                 0.02 * std::sin(2 * std::numbers::pi * (3 * ys - 0.02 * t)) *
                     std::cos(std::numbers::pi * xs);
      for (const Blob& b : kBlobs) {
        const double yb = h * std::fmod(b.y0 + b.rise * t / h + 1.0, 1.0);
        const double xb = w * (0.5 + 0.3 * std::sin(b.phase + 0.03 * t));
        const double dx = (x - xb) / kSigmaX, dy = (y - yb) / kSigmaY;
        e -= kDepth * std::exp(-0.5 * (dx * dx + dy * dy));
      }
      eps[g.cell(i, j)] = std::clamp(e, 0.4, 1.0);
    }
  }
}

// b = -(rho / dt) D(eps_f u*) for step k: u* on the interior x-faces and on the y-faces above
// each cell (the outlet faces included) smooth plus random, the inflow eps_g U at the bottom
// faces, no flux through the walls.
void FillRhs(const Grid& g, int k, const std::vector<double>& eps,
             const std::vector<double>& coeff_x, const std::vector<double>& coeff_y,
             Eigen::VectorXd& b) {
  constexpr double kU = 4.9, kRhoOverDt = 1.2 / 2e-4;
  const double t = StepTime(g, k);
  const auto step = static_cast<std::uint64_t>(k);
  const double dx = g.dx(), dy = g.dy();
  std::vector<double> flux_x(g.cells(), 0.0), flux_y(g.cells(), 0.0);
  for (int j = 0; j < g.ny; ++j) {
    for (int i = 0; i < g.nx; ++i) {
      const std::size_t c = g.cell(i, j);
      const double xs = g.xc(i) / g.width_m, ys = g.yc(j) / g.height_m;
      const double xf = (i + 1) * dx / g.width_m, yf = (j + 1) * dy / g.height_m;
      if (i + 1 < g.nx) {
        const double u = 0.3 * std::sin(std::numbers::pi * xf) *
                             std::cos(2 * std::numbers::pi * (2 * ys - 0.01 * t)) +
                         0.2 * Noise(1, c, 0) + 0.05 * Noise(2, c, step);
        flux_x[c] = coeff_x[c] * u;
      }
      const double v =
          kU +
          0.5 * std::cos(std::numbers::pi * xs) * std::sin(2 * std::numbers::pi * (yf - 0.01 * t)) +
          0.3 * Noise(3, c, 0) + 0.08 * Noise(4, c, step);
      flux_y[c] = coeff_y[c] * v;
    }
  }
  b.resize(static_cast<Eigen::Index>(g.cells()));
  for (int j = 0; j < g.ny; ++j) {
    for (int i = 0; i < g.nx; ++i) {
      const std::size_t c = g.cell(i, j);
      const double west = i > 0 ? flux_x[c - 1] : 0.0;
      const double south = j > 0 ? flux_y[g.cell(i, j - 1)] : eps[c] * kU;
      const double div = (flux_x[c] - west) / dx + (flux_y[c] - south) / dy;
      b[static_cast<Eigen::Index>(c)] = -kRhoOverDt * div;
    }
  }
}

// One step's system, and riser's sparse operator of it (kCgDiagonal assembles a_ exactly as every
// sparse method does, and prepares only a diagonal): the reference for the residuals.
class StepSystems {
 public:
  explicit StepSystems(const Grid& g)
      : grid_(g), reference_(g, false, false, PressureMethod::kCgDiagonal, 1) {}

  void Make(int k) {
    FillEps(grid_, StepTime(grid_, k), eps_);
    reference_.VoidFractionFaceCoefficients(eps_, coeff_x_, coeff_y_);
    reference_.SetFaceCoefficients(coeff_x_, coeff_y_);
    FillRhs(grid_, k, eps_, coeff_x_, coeff_y_, b_);
    b_norm_ = std::sqrt(FixedOrderDot(b_.data(), b_.data(), static_cast<std::size_t>(b_.size())));
  }

  // ||A p - b||_2 / ||b||_2 with riser's operator.
  double RelativeResidual(const Eigen::VectorXd& p) const {
    const Eigen::VectorXd r = reference_.matrix() * p - b_;
    return std::sqrt(FixedOrderDot(r.data(), r.data(), static_cast<std::size_t>(r.size()))) /
           b_norm_;
  }

  const std::vector<double>& coeff_x() const { return coeff_x_; }
  const std::vector<double>& coeff_y() const { return coeff_y_; }
  const Eigen::VectorXd& b() const { return b_; }
  double b_norm() const { return b_norm_; }
  const Eigen::SparseMatrix<double>& matrix() const { return reference_.matrix(); }

 private:
  Grid grid_;
  GasPressureSystem reference_;
  std::vector<double> eps_, coeff_x_, coeff_y_;
  Eigen::VectorXd b_;
  double b_norm_ = 0;
};

// FNV-1a over the bits of the solutions.
void HashBits(const Eigen::VectorXd& p, std::uint64_t& hash) {
  for (Eigen::Index c = 0; c < p.size(); ++c) {
    std::uint64_t bits;
    std::memcpy(&bits, &p[c], sizeof bits);
    for (int byte = 0; byte < 8; ++byte) {
      hash ^= (bits >> (8 * byte)) & 0xFF;
      hash *= 0x100000001B3ull;
    }
  }
}

struct RunTotals {
  double solve_s = 0, cpu_s = 0, setup_s = 0, iterations = 0, rel_residual = 0, refactors = 0;
  double stencil_mismatch = 0;
  std::uint64_t hash = 0xCBF29CE484222325ull;
};

void ReportCounters(benchmark::State& state, const Grid& g, const RunTotals& t,
                    const std::string& name, bool warm) {
  const double n = static_cast<double>(state.iterations());
  state.counters["cells"] = static_cast<double>(g.cells());
  state.counters["iterations"] = t.iterations / n;
  state.counters["solve_ms"] = 1e3 * t.solve_s / n;
  state.counters["cpu_ms"] = 1e3 * t.cpu_s / n;
  state.counters["setup_ms"] = 1e3 * t.setup_s / n;
  state.counters["setup_share"] = t.setup_s / t.solve_s;
  state.counters["ns_per_cell"] = 1e9 * t.solve_s / n / static_cast<double>(g.cells());
  state.counters["rel_residual"] = t.rel_residual;
  char hash[24];
  std::snprintf(hash, sizeof hash, "%016llx", static_cast<unsigned long long>(t.hash));
  state.SetLabel(name + (warm ? "/warm" : "/zero") + " bits=" + hash);
}

// riser's GasPressureSystem: SetFaceCoefficients (the new operator) and Solve.
void BM_Riser(benchmark::State& state, const Grid& g, RiserMethod m, bool warm) {
  StepSystems steps(g);
  GasPressureSystem sys(g, false, false, m.method, 2000);
  const auto n = static_cast<Eigen::Index>(g.cells());
  Eigen::VectorXd p = Eigen::VectorXd::Zero(n);
  const double sqrt_cells = std::sqrt(static_cast<double>(g.cells()));
  int k = 0;
  auto solve = [&](double& setup_s, double& cpu_s) {
    steps.Make(k++);
    if (!warm) p.setZero();
    const double target = 10 * kRelativeTolerance * steps.b_norm() / sqrt_cells;
    const double c0 = ThreadSeconds();
    const auto t0 = Clock::now();
    sys.SetFaceCoefficients(steps.coeff_x(), steps.coeff_y());
    const auto t1 = Clock::now();
    const PressureSolveStats s = sys.Solve(steps.b(), p, target);
    const auto t2 = Clock::now();
    cpu_s = ThreadSeconds() - c0;
    setup_s = std::chrono::duration<double>(t1 - t0).count();
    if (!s.solver_ok) state.SkipWithError("riser solver failed");
    return std::make_pair(std::chrono::duration<double>(t2 - t0).count(), s);
  };
  double setup_s = 0, cpu_s = 0;
  for (int w = 0; w < kWarmupSteps; ++w) solve(setup_s, cpu_s);
  RunTotals t;
  for (auto _ : state) {
    const auto [seconds, s] = solve(setup_s, cpu_s);
    state.SetIterationTime(seconds);
    t.solve_s += seconds;
    t.cpu_s += cpu_s;
    t.setup_s += setup_s;
    t.iterations += s.iterations;
    t.refactors += s.refactorized ? 1 : 0;
    t.rel_residual = std::max(t.rel_residual, steps.RelativeResidual(p));
    HashBits(p, t.hash);
  }
  ReportCounters(state, g, t, m.name, warm);
  if (m.method == PressureMethod::kCgLaggedLdlt) {
    state.counters["refactor_share"] = t.refactors / static_cast<double>(state.iterations());
  }
}

// HYPRE's Struct interface on the grid: cells (i, j) of one box [0, nx - 1] x [0, ny - 1], a
// 5-point stencil, one MPI process.
class HypreStruct {
 public:
  static constexpr int kEntries = 5;  // centre, west, east, south, north

  explicit HypreStruct(const Grid& g) : grid_(g), upper_{g.nx - 1, g.ny - 1} {
    HYPRE_StructGridCreate(MPI_COMM_WORLD, 2, &hgrid_);
    HYPRE_StructGridSetExtents(hgrid_, lower_.data(), upper_.data());
    HYPRE_StructGridAssemble(hgrid_);
    HYPRE_StructStencilCreate(2, kEntries, &stencil_);
    std::array<std::array<int, 2>, kEntries> offsets = {{{0, 0}, {-1, 0}, {1, 0}, {0, -1}, {0, 1}}};
    for (int e = 0; e < kEntries; ++e)
      HYPRE_StructStencilSetElement(stencil_, e, offsets[e].data());
    HYPRE_StructMatrixCreate(MPI_COMM_WORLD, hgrid_, stencil_, &a_);
    HYPRE_StructMatrixInitialize(a_);
    HYPRE_StructVectorCreate(MPI_COMM_WORLD, hgrid_, &b_);
    HYPRE_StructVectorInitialize(b_);
    HYPRE_StructVectorCreate(MPI_COMM_WORLD, hgrid_, &x_);
    HYPRE_StructVectorInitialize(x_);
    values_.resize(kEntries * g.cells());
  }
  ~HypreStruct() {
    HYPRE_StructVectorDestroy(x_);
    HYPRE_StructVectorDestroy(b_);
    HYPRE_StructMatrixDestroy(a_);
    HYPRE_StructStencilDestroy(stencil_);
    HYPRE_StructGridDestroy(hgrid_);
  }
  HypreStruct(const HypreStruct&) = delete;
  HypreStruct& operator=(const HypreStruct&) = delete;

  // The operator from the face coefficients k_f as GasPressureSystem assembles it: k_f / h^2 per
  // interior face, the outlet's 2 k_f / dy^2 on the diagonal, nothing for the walls and the inlet
  // (their stencil entries 0). The diagonal sums its terms in the order of riser's assembly by
  // faces (the face below, left, right, above), so every entry has riser's bits.
  void SetOperator(const std::vector<double>& coeff_x, const std::vector<double>& coeff_y) {
    const int nx = grid_.nx, ny = grid_.ny;
    const double idx2 = 1.0 / (grid_.dx() * grid_.dx());
    const double idy2 = 1.0 / (grid_.dy() * grid_.dy());
    for (int j = 0; j < ny; ++j) {
      for (int i = 0; i < nx; ++i) {
        const std::size_t c = grid_.cell(i, j);
        const double west = i > 0 ? coeff_x[c - 1] * idx2 : 0.0;
        const double east = i + 1 < nx ? coeff_x[c] * idx2 : 0.0;
        const double south = j > 0 ? coeff_y[c - static_cast<std::size_t>(nx)] * idy2 : 0.0;
        const double north = j + 1 < ny ? coeff_y[c] * idy2 : 0.0;
        double diag = 0.0;
        diag += south;
        diag += west;
        diag += east;
        diag += j + 1 < ny ? north : 2.0 * coeff_y[c] * idy2;
        double* v = &values_[kEntries * c];
        v[0] = diag;
        v[1] = -west;
        v[2] = -east;
        v[3] = -south;
        v[4] = -north;
      }
    }
    std::array<int, kEntries> entries = {0, 1, 2, 3, 4};
    HYPRE_StructMatrixSetBoxValues(a_, lower_.data(), upper_.data(), kEntries, entries.data(),
                                   values_.data());
    HYPRE_StructMatrixAssemble(a_);
  }

  void SetVectors(const Eigen::VectorXd& b, const Eigen::VectorXd& x) {
    HYPRE_StructVectorSetBoxValues(b_, lower_.data(), upper_.data(), const_cast<double*>(b.data()));
    HYPRE_StructVectorAssemble(b_);
    HYPRE_StructVectorSetBoxValues(x_, lower_.data(), upper_.data(), const_cast<double*>(x.data()));
    HYPRE_StructVectorAssemble(x_);
  }

  void GetSolution(Eigen::VectorXd& x) {
    HYPRE_StructVectorGetBoxValues(x_, lower_.data(), upper_.data(), x.data());
  }

  // The largest difference between HYPRE's stored stencil entries and riser's sparse A.
  double StencilMismatch(const Eigen::SparseMatrix<double>& a) {
    std::array<int, kEntries> entries = {0, 1, 2, 3, 4};
    std::vector<double> stored(values_.size());
    HYPRE_StructMatrixGetBoxValues(a_, lower_.data(), upper_.data(), kEntries, entries.data(),
                                   stored.data());
    const auto nx = static_cast<Eigen::Index>(grid_.nx);
    double mismatch = 0;
    for (Eigen::Index c = 0; c < a.outerSize(); ++c) {
      std::array<double, kEntries> expected{};
      const Eigen::Index i = c % nx;
      // A is symmetric: column c holds row c. Wall and inlet neighbours have no entry.
      for (Eigen::SparseMatrix<double>::InnerIterator it(a, c); it; ++it) {
        const Eigen::Index r = it.row();
        const int e = r == c                     ? 0
                      : r == c - 1 && i > 0      ? 1
                      : r == c + 1 && i + 1 < nx ? 2
                      : r == c - nx              ? 3
                      : r == c + nx              ? 4
                                                 : -1;
        if (e < 0) return INFINITY;  // not a 5-point neighbour
        expected[static_cast<std::size_t>(e)] = it.value();
      }
      for (int e = 0; e < kEntries; ++e) {
        mismatch = std::max(
            mismatch,
            std::abs(stored[kEntries * static_cast<std::size_t>(c) + static_cast<std::size_t>(e)] -
                     expected[static_cast<std::size_t>(e)]));
      }
    }
    return mismatch;
  }

  // Creates and sets up the method's solver on the current A, b, x (zero_guess: x is 0).
  void Setup(HypreMethod m, bool zero_guess) {
    method_ = m;
    switch (m) {
      case HypreMethod::kPfmg:
        HYPRE_StructPFMGCreate(MPI_COMM_WORLD, &solver_);
        ConfigurePfmg(solver_, kMaxIterations, kRelativeTolerance);
        if (zero_guess) HYPRE_StructPFMGSetZeroGuess(solver_);
        HYPRE_StructPFMGSetup(solver_, a_, b_, x_);
        break;
      case HypreMethod::kSmg:
        HYPRE_StructSMGCreate(MPI_COMM_WORLD, &solver_);
        ConfigureSmg(solver_, kMaxIterations, kRelativeTolerance);
        if (zero_guess) HYPRE_StructSMGSetZeroGuess(solver_);
        HYPRE_StructSMGSetup(solver_, a_, b_, x_);
        break;
      case HypreMethod::kPcgPfmg:
      case HypreMethod::kPcgSmg:
      case HypreMethod::kPcgDiagonal:
        HYPRE_StructPCGCreate(MPI_COMM_WORLD, &solver_);
        HYPRE_StructPCGSetTol(solver_, kRelativeTolerance);
        HYPRE_StructPCGSetTwoNorm(solver_, 1);  // ||r||_2 / ||b||_2, not the preconditioned norm
        HYPRE_StructPCGSetRelChange(solver_, 0);
        HYPRE_StructPCGSetMaxIter(solver_, kMaxIterations);
        // The true residual at the end, and more iterations if it misses the criterion (as
        // riser's Pcg restarts from its true residual). The struct PCG is the generic one.
        HYPRE_PCGSetRecomputeResidual(reinterpret_cast<HYPRE_Solver>(solver_), 1);
        // The multigrid preconditioners: one V-cycle from zero with symmetric smoothing, an SPD
        // preconditioner.
        if (m == HypreMethod::kPcgPfmg) {
          HYPRE_StructPFMGCreate(MPI_COMM_WORLD, &precond_);
          ConfigurePfmg(precond_, 1, 0.0);
          HYPRE_StructPFMGSetZeroGuess(precond_);
          HYPRE_StructPCGSetPrecond(solver_, HYPRE_StructPFMGSolve, HYPRE_StructPFMGSetup,
                                    precond_);
        } else if (m == HypreMethod::kPcgSmg) {
          HYPRE_StructSMGCreate(MPI_COMM_WORLD, &precond_);
          ConfigureSmg(precond_, 1, 0.0);
          HYPRE_StructSMGSetZeroGuess(precond_);
          HYPRE_StructPCGSetPrecond(solver_, HYPRE_StructSMGSolve, HYPRE_StructSMGSetup, precond_);
        } else {
          HYPRE_StructPCGSetPrecond(solver_, HYPRE_StructDiagScale, HYPRE_StructDiagScaleSetup,
                                    nullptr);
        }
        HYPRE_StructPCGSetup(solver_, a_, b_, x_);
        break;
    }
  }

  // Solves with the solver of Setup; returns the iterations.
  int Solve() {
    int iterations = 0;
    switch (method_) {
      case HypreMethod::kPfmg:
        HYPRE_StructPFMGSolve(solver_, a_, b_, x_);
        HYPRE_StructPFMGGetNumIterations(solver_, &iterations);
        break;
      case HypreMethod::kSmg:
        HYPRE_StructSMGSolve(solver_, a_, b_, x_);
        HYPRE_StructSMGGetNumIterations(solver_, &iterations);
        break;
      case HypreMethod::kPcgPfmg:
      case HypreMethod::kPcgSmg:
      case HypreMethod::kPcgDiagonal:
        HYPRE_StructPCGSolve(solver_, a_, b_, x_);
        HYPRE_StructPCGGetNumIterations(solver_, &iterations);
        break;
    }
    return iterations;
  }

  void Destroy() {
    switch (method_) {
      case HypreMethod::kPfmg:
        HYPRE_StructPFMGDestroy(solver_);
        break;
      case HypreMethod::kSmg:
        HYPRE_StructSMGDestroy(solver_);
        break;
      case HypreMethod::kPcgPfmg:
      case HypreMethod::kPcgSmg:
      case HypreMethod::kPcgDiagonal:
        HYPRE_StructPCGDestroy(solver_);
        if (method_ == HypreMethod::kPcgPfmg) HYPRE_StructPFMGDestroy(precond_);
        if (method_ == HypreMethod::kPcgSmg) HYPRE_StructSMGDestroy(precond_);
        break;
    }
    solver_ = precond_ = nullptr;
  }

 private:
  // Red/black Gauss-Seidel, symmetric (red-black before the coarse grid, black-red after), one
  // sweep each way, Galerkin coarse operators: hypre's usual choice for PFMG, also as a solver.
  // On these systems two sweeps each way, or no skipped relaxation (SetSkipRelax(s, 0)), halve
  // the V-cycles of PFMG as a solver at about the same time per solve.
  static void ConfigurePfmg(HYPRE_StructSolver s, int max_iterations, double tol) {
    HYPRE_StructPFMGSetMaxIter(s, max_iterations);
    HYPRE_StructPFMGSetTol(s, tol);
    HYPRE_StructPFMGSetRelChange(s, 0);
    HYPRE_StructPFMGSetRAPType(s, 0);
    HYPRE_StructPFMGSetRelaxType(s, 2);
    HYPRE_StructPFMGSetNumPreRelax(s, 1);
    HYPRE_StructPFMGSetNumPostRelax(s, 1);
    HYPRE_StructPFMGSetLogging(s, 0);
  }
  static void ConfigureSmg(HYPRE_StructSolver s, int max_iterations, double tol) {
    HYPRE_StructSMGSetMemoryUse(s, 0);
    HYPRE_StructSMGSetMaxIter(s, max_iterations);
    HYPRE_StructSMGSetTol(s, tol);
    HYPRE_StructSMGSetRelChange(s, 0);
    HYPRE_StructSMGSetNumPreRelax(s, 1);
    HYPRE_StructSMGSetNumPostRelax(s, 1);
    HYPRE_StructSMGSetLogging(s, 0);
  }

  Grid grid_;
  std::array<int, 2> lower_{0, 0};
  std::array<int, 2> upper_;
  HYPRE_StructGrid hgrid_ = nullptr;
  HYPRE_StructStencil stencil_ = nullptr;
  HYPRE_StructMatrix a_ = nullptr;
  HYPRE_StructVector b_ = nullptr, x_ = nullptr;
  HYPRE_StructSolver solver_ = nullptr, precond_ = nullptr;
  HypreMethod method_ = HypreMethod::kPfmg;
  std::vector<double> values_;
};

// HYPRE: the new operator and vectors, a new solver and its Setup, Solve, the solution fetched.
void BM_Hypre(benchmark::State& state, const Grid& g, HypreMethodInfo m, bool warm) {
  StepSystems steps(g);
  HypreStruct hypre(g);
  const auto n = static_cast<Eigen::Index>(g.cells());
  Eigen::VectorXd p = Eigen::VectorXd::Zero(n);
  int k = 0;
  RunTotals t;
  auto solve = [&](double& setup_s, double& cpu_s, int& iterations) {
    steps.Make(k++);
    if (!warm) p.setZero();
    const double c0 = ThreadSeconds();
    const auto t0 = Clock::now();
    hypre.SetOperator(steps.coeff_x(), steps.coeff_y());
    hypre.SetVectors(steps.b(), p);
    hypre.Setup(m.method, !warm);
    const auto t1 = Clock::now();
    iterations = hypre.Solve();
    hypre.GetSolution(p);
    hypre.Destroy();
    const auto t2 = Clock::now();
    cpu_s = ThreadSeconds() - c0;
    setup_s = std::chrono::duration<double>(t1 - t0).count();
    t.stencil_mismatch = std::max(t.stencil_mismatch, hypre.StencilMismatch(steps.matrix()));
    return std::chrono::duration<double>(t2 - t0).count();
  };
  double setup_s = 0, cpu_s = 0;
  int iterations = 0;
  for (int w = 0; w < kWarmupSteps; ++w) solve(setup_s, cpu_s, iterations);
  for (auto _ : state) {
    const double seconds = solve(setup_s, cpu_s, iterations);
    state.SetIterationTime(seconds);
    t.solve_s += seconds;
    t.cpu_s += cpu_s;
    t.setup_s += setup_s;
    t.iterations += iterations;
    t.rel_residual = std::max(t.rel_residual, steps.RelativeResidual(p));
    HashBits(p, t.hash);
  }
  ReportCounters(state, g, t, m.name, warm);
  state.counters["stencil_mismatch"] = t.stencil_mismatch;
}

void RegisterAll() {
  for (const int nx : kGridNx) {
    const Grid g = RiserGrid(nx);
    const std::string grid = std::to_string(g.nx) + "x" + std::to_string(g.ny);
    for (const bool warm : {true, false}) {
      const std::string start = warm ? "/warm" : "/zero";
      const auto finish = [](benchmark::internal::Benchmark* b) {
        b->UseManualTime()->Iterations(kSteps)->Unit(benchmark::kMillisecond);
      };
      for (const RiserMethod& m : kRiserMethods) {
        finish(benchmark::RegisterBenchmark(
            ("BM_Pressure/" + grid + "/" + m.name + start).c_str(),
            [g, m, warm](benchmark::State& s) { BM_Riser(s, g, m, warm); }));
      }
      for (const HypreMethodInfo& m : kHypreMethods) {
        if (nx > m.max_nx) continue;
        finish(benchmark::RegisterBenchmark(
            ("BM_Pressure/" + grid + "/" + m.name + start).c_str(),
            [g, m, warm](benchmark::State& s) { BM_Hypre(s, g, m, warm); }));
      }
    }
  }
}

}  // namespace
}  // namespace riser::solver

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  HYPRE_Init();
  benchmark::Initialize(&argc, argv);
  int rc = 0;
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) {
    rc = 1;
  } else {
    riser::solver::RegisterAll();
    benchmark::RunSpecifiedBenchmarks();
  }
  benchmark::Shutdown();
  HYPRE_Finalize();
  MPI_Finalize();
  return rc;
}
