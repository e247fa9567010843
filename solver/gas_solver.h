// Gas phase of the seed paper (Sec. 3.1, Eq. 6-11): void-fraction-weighted Navier-Stokes with an
// LES eddy viscosity, on the staggered (MAC) grid of GasFields, advanced by a fractional-step
// (Chorin) projection.
//
// The gas is treated as incompressible at the Table 1 density: the fastest gas speed, ~1.5 x 4.9
// m/s, is Mach ~0.02 against the 347 m/s sound speed of air at 300 K (Mach ~0.015 at U_g), so
// density changes are O(Ma^2) ~ 2e-4 and rho_g is a constant. Eq. (6) then constrains the
// velocity through the void fraction alone: d eps_g / dt + div(eps_g u) = 0.
//
// Boundaries (from the grid's periodic flags, forced periodic in x and y for the periodic box):
//  x: no-slip walls at x = 0 and x = width (u = 0 on the wall faces, v mirrored in ghost cells),
//     or periodic (u face i = nx is the same face as i = 0; both are stored and kept equal).
//  y: uniform inlet at y = 0 with eps_g v = U_g (v = U_g / eps_g of the first cell, u = 0) and a
//     pressure outlet at y = height (p = outlet_pressure_pa on the boundary, zero-gradient
//     velocity); or periodic (v face j = ny equals j = 0). Periodic in y the gravity term is
//     dropped: p is then the periodic part of the pressure and the hydrostatic -rho_g g y that
//     balances the gas weight is implied (the parcel side must add that buoyancy itself).
#pragma once

#include <cstdint>
#include <vector>

#include "solver/case_params.h"
#include "solver/fields.h"
#include "solver/gas_pressure.h"

namespace riser::solver {

struct GasSolverOptions {
  // The fastest method (docs/gas.md: against multigrid and HYPRE up to 320 x 1200 cells); periodic
  // in y the system falls back to kCgLaggedLdlt.
  PressureMethod pressure_method = PressureMethod::kCgSeparable;
  // Required accuracy of the pressure solve: the largest continuity residual it leaves in a cell,
  // |D(eps u) + d eps/dt| h / U_ref (h = min(dx, dy), U_ref = max(U_g, max |u*|)) [-].
  double pressure_tolerance = 1e-10;
  int pressure_max_iterations = 2000;  // CG only
  // A step stops the run when any |u| exceeds this factor times max(U_g, 1 m/s) (490 m/s in the
  // riser, 100 m/s in the channel and the box): far past Mach 0.3, where the incompressible model
  // no longer holds, so a velocity there is a blow-up, not physics.
  double velocity_limit_factor = 100.0;
  double les_c_eps = 0.0;  // C_eps of the Yoshizawa closure; <= 0: kYoshizawaCeps (1.0)
  // Point-implicit interphase drag: the drag on the gas is taken at the new gas velocity,
  // beta (v_p - u^{n+1}) = -S - beta (u^{n+1} - u^n), beta = fields.drag_coeff. Both the
  // predictor's increment and the pressure correction are scaled by d_f = 1 / (1 + dt beta_f /
  // (rho_g eps_f)) and the pressure operator carries eps_f d_f on its faces (partial elimination),
  // so a steady state satisfies the momentum balance with the full drag S for any dt (docs/gas.md).
  // Explicit coupling is unstable once dt exceeds ~2 rho_g eps_g / beta, which dense cells reach at
  // any practical step (eps_s = 0.1: 2.5e-4 s). Off, the exchange is exact step by step; on, the
  // gas impulse differs from the deposited one by beta (u^{n+1} - u^n) dt, which vanishes in steady
  // flow (the test GasDragCoupling.* in tests/gas_drag_coupling_test.cpp).
  bool implicit_drag = true;
  // How the projection closes the point-implicit drag (both give the full drag S at a steady state
  // for any dt; docs/gas.md, "Interphase drag"):
  //  true:  incremental projection (Goda / van Kan): the predictor carries -grad p^n / rho inside
  //         the damped increment and the operator (eps_f alone) solves for the increment
  //         p^{n+1} - p^n, corrected undamped. The step differs from the exact point-implicit step
  //         by (1 - d_f) (dt / rho) grad (p^{n+1} - p^n), which vanishes at a steady state. The
  //         default: the operator keeps the smooth eps_f, so the separable preconditioner needs
  //         ~12 CG iterations on the demo riser, as without drag.
  //  false: partial elimination, the pressure correction scaled by d_f and the operator's faces by
  //         eps_f d_f: the step is the exact point-implicit step, but the faces of dense cells
  //         (d_f ~ 0.3) make the operator rough and the separable preconditioner needs ~53
  //         iterations. Over 3 seeds of the demo riser (2.5 s) the two give the same pressure
  //         gradient and solids profile within the seed scatter.
  bool incremental_pressure = true;
  // Stop a step whose convective CFL number exceeds kCflLimit or whose viscous number exceeds
  // kViscousLimit before computing it. false only for the stability map (bench/stability_map.cpp),
  // which measures where the scheme itself fails, and for a case with
  // models.unguarded_stability_study (the constructor then clears it); the non-finite and
  // velocity-bound checks after the step stay on either way.
  bool enforce_step_limits = true;
};

// What one Step did (all from the end of the step).
struct GasStepStats {
  std::uint64_t step = 0;
  double time_s = 0;             // time at the start of the step [s]
  double dt_s = 0;               // step size [s]
  int pressure_iterations = 0;   // CG iterations, 1 for the direct solve
  double pressure_residual = 0;  // largest continuity residual left, in units of U_ref / h [-]
  double pressure_relative_residual = 0;  // ||A p - b|| / ||b|| of the pressure system [-]
  bool pressure_reassembled = false;      // eps_g changed: A rebuilt
  bool pressure_refactorized = false;     // an LDLT factorisation was computed this step
  double divergence_linf = 0;    // max_c |D(eps u^{n+1})_c + (eps^{n+1} - eps^n)_c / dt| [1/s]
  double divergence_before = 0;  // the same for the predicted u* [1/s] (what was removed)
  double inflow_kg_s_m = 0;      // rho_g sum eps v dx over the inlet faces [kg/(s m)]
  double outflow_kg_s_m = 0;     // rho_g sum eps v dx over the outlet faces [kg/(s m)]
  double cfl = 0;                // convective Courant number dt max(|u|/dx + |v|/dy) [-]
  double viscous_number = 0;     // dt max nu_eff (1/dx^2 + 1/dy^2) [-]
  double donor_cell_gamma = 0;   // upwind weight of the convective scheme this step [-]
  double step_seconds = 0;       // wall time of the whole step [s]
  double pressure_seconds = 0;   // wall time of assembly + factorisation + solve [s]
  double pressure_share() const { return step_seconds > 0 ? pressure_seconds / step_seconds : 0; }
};

// What a restart needs besides the fields: the void fractions of the last two steps (the
// continuity source), the last step size, the pressure warm start and the pressure system.
struct GasSolverState {
  std::vector<double> eps_now, eps_before;
  double dt_last = 0;
  std::vector<double> phi;  // pressure relative to the gauge offset (the CG initial guess)
  PressureSystemState pressure;
};

class GasSolver {
 public:
  // Convective Courant number above which explicit transport is unstable.
  static constexpr double kCflLimit = 1.0;
  // Viscous number dt nu (1/dx^2 + 1/dy^2) above which explicit diffusion is unstable.
  static constexpr double kViscousLimit = 0.5;

  // Binds to fields (kept by reference; its grid fixes the mesh, and params.nx/ny, when set, must
  // agree; throws std::invalid_argument otherwise or for rho_g <= 0). Velocities are left as they
  // are (zero from GasFields: the paper's initial state). eps_g as it is now is the reference for
  // the first step's d eps / dt.
  GasSolver(const CaseParams& params, GasFields& fields, GasSolverOptions options = {});

  // Largest stable step [s]: cfl / max(|u|/dx + |v|/dy) (inlet speed included) and
  // cfl * kViscousLimit / max(nu_eff (1/dx^2 + 1/dy^2)), clamped to [dt_min_s, dt_max_s]
  // (a bound <= 0 is ignored).
  double StableDt() const;
  // The step the case asks for: StableDt() when adaptive, fixed_dt_s otherwise.
  double CaseDt() const;

  // Advances the gas by dt (Eq. 6-9): LES viscosity from u^n (Eq. 11), explicit predictor with
  // the -S_p-g source of fields.drag_x/y (Eq. 10, point-implicit in beta = fields.drag_coeff) and
  // gravity, projection onto
  // D(eps u) = -(eps_now - eps_last_step) / dt. Throws DivergenceError (with step and time) for a
  // step above the CFL or viscous limit, a pressure solve that does not converge, a non-finite or
  // unbounded velocity or pressure, or eps_g outside (0, 1].
  void Step(double dt, std::uint64_t step, double time_s);

  // Eq. (11) with the Yoshizawa closure (solver/sgs_yoshizawa.h) into fields.mu_t; zero when
  // models.les is off. Called by Step; public for tests and for output.
  void UpdateEddyViscosity();
  // |S| = (2 S_ij S_ij)^(1/2) at every cell centre from the current velocity [1/s].
  std::vector<double> StrainRateMagnitude() const;
  // Sets v = U_g / eps_g (interstitial plug flow, eps_g v = U_g) and u = 0 everywhere.
  void InitializeUniformFlow();
  // Takes fields.eps_g as it is now as eps^n of the next step (no d eps/dt source from whatever
  // changed it since the last step): call after an initial deposit made after construction.
  void ResetVoidFractionReference();

  // Discrete continuity residual D(eps u)_c + (eps^{n+1} - eps^n)_c / dt of the last step [1/s].
  std::vector<double> Divergence() const;
  double InflowMassFlux() const;   // [kg/(s m)] per unit depth, 0 when periodic in y
  double OutflowMassFlux() const;  // [kg/(s m)]

  double filter_width() const { return delta_; }             // Delta of Eq. (11) [m]
  double les_cv() const { return c_v_; }                     // C_v used [-]
  double velocity_limit() const { return velocity_limit_; }  // [m/s]
  bool periodic_x() const { return periodic_x_; }
  bool periodic_y() const { return periodic_y_; }
  const GasStepStats& last_stats() const { return stats_; }
  GasSolverState State() const;
  void Restore(const GasSolverState& s);
  const GasFields& fields() const { return f_; }

 private:
  double U(int i, int j) const;  // u with ghost values, i in [-1, nx+1], j in [-1, ny]
  double V(int i, int j) const;  // v with ghost values, i in [-1, nx], j in [-1, ny+1]
  double C(const std::vector<double>& a, int i, int j) const;  // cell value, wrapped or clamped
  double C(const double* a, int i, int j) const;               // the same on a raw cell array
  struct FaceEps {
    double left, right, bottom, top;  // eps_f of a cell's four faces [-]
  };
  template <bool kInRange>
  FaceEps FaceVoidFractions(const std::vector<double>& eps, int i, int j) const;
  double GaugeOffset() const;        // p_out (0 when periodic in y) [Pa]
  double MaxConvectiveRate() const;  // max |u|/dx + max |v|/dy incl. inlet [1/s]
  double MaxViscousRate() const;     // max nu_eff (1/dx^2 + 1/dy^2) [1/s]
  void ApplyInlet();
  void ComputeStresses();             // cell divergence, tau_xx, tau_yy, corner tau_xy of Eq. (8)
  void UpdateDragDamping(double dt);  // damp_u_, damp_v_, coeff_x_, coeff_y_ for this step
  struct GhostAccess;                 // the predictor's accessors (gas_solver.cpp)
  struct PlainAccess;
  void Predict(double dt, double gamma);  // u_star_, v_star_ (donor-cell blend gamma)
  void PredictU(double dt, double gamma);
  void PredictV(double dt, double gamma);
  // The predictors with the drag and incremental-pressure switches as constants, so that the
  // interior loop has no run-time select and vectorises.
  template <bool kDrag, bool kIncremental>
  void PredictUWith(double dt, double gamma);
  template <bool kDrag, bool kIncremental>
  void PredictVWith(double dt, double gamma);
  template <bool kDampCorrection>
  void CorrectVelocityWith(double dt, const Eigen::VectorXd& x);
  void SetVStarEndRows();
  void Project(double dt, std::uint64_t step, double time_s);
  double ProjectionRhs(double dt);  // rhs_; returns max |D(eps u*) + d eps/dt| [1/s]
  PressureSolveStats SolvePressure(double dt, Eigen::VectorXd& x, std::uint64_t step, double time_s,
                                   double& residual);
  void CorrectVelocity(double dt, const Eigen::VectorXd& x);  // f_.u, f_.v from u*, v*, grad x
  void Check(std::uint64_t step, double time_s) const;
  void CheckInputs(double dt, std::uint64_t step, double time_s) const;  // dt, eps_g, S_p-g
  void CheckStepLimits(double dt, std::uint64_t step, double time_s);    // CFL and viscous number
  double DonorCellGamma(double dt) const;  // min(1, max face Courant number)

  CaseParams p_;
  GasFields& f_;
  GasSolverOptions opt_;
  int nx_, ny_;
  double dx_, dy_;
  bool periodic_x_, periodic_y_;
  double delta_;           // LES filter width [m]
  double c_v_, c_eps_;     // closure constants
  double velocity_limit_;  // [m/s]
  // The explicit cell and face loops (strain rate, eddy viscosity, stresses, predictor) run their
  // rows on the OpenMP threads from this many cells on. Every value they write depends on the old
  // fields only, so the thread count changes no bit.
  static constexpr int kParallelRowsMinCells = 2048;
  bool parallel_rows_ = false;
  GasPressureSystem pressure_;
  std::vector<double> eps_now_;     // eps_g of the last step (n+1) [-]
  std::vector<double> eps_before_;  // eps_g of the step before (n): d eps/dt = (now - before)/dt
  double dt_last_ = 0;              // size of the last step (0: none yet) [s]
  std::vector<double> u_star_, v_star_;  // predicted velocities, layout of u and v
  std::vector<double> div_u_;            // div u at cells [1/s]
  std::vector<double> tau_xx_, tau_yy_;  // Eq. (8) normal stresses at cells [Pa]
  std::vector<double> tau_xy_;  // Eq. (8) shear stress at cell corners, (nx+1) x (ny+1) [Pa]
  // Point-implicit drag factor d_f of every u and v face (layouts of u and v; 1 when off) and the
  // pressure operator's face coefficients eps_f d_f (x-face right of / y-face above each cell).
  std::vector<double> damp_u_, damp_v_;
  std::vector<double> coeff_x_, coeff_y_;
  Eigen::VectorXd rhs_, phi_;    // pressure system right-hand side and solution
  Eigen::VectorXd dphi_;         // incremental projection: the pressure increment of the step
  std::vector<double> phi_old_;  // incremental projection: phi of the last step, for Predict
  GasStepStats stats_;
};

}  // namespace riser::solver
