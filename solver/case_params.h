// The case as the solver sees it: plain values in SI units, every sub-model switch resolved
// (scene defaults applied). Built from the protobuf riser.v1.Case by casespec::ToSolverParams, the
// one translation function; the solver never sees protobuf.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace riser::solver {

enum class Scene { kRiser, kPeriodicBox, kSingleParcel, kGasChannel };
enum class CollisionScheme { kNone, kModifiedNanbu, kNtc };
enum class WallRestitution { kConstant, kImpactAngle };  // constant e, or Eq. (31)
enum class DragIntegration { kExponential, kExplicitEuler };
// How the 2D domain maps to 3D concentrations.
//  kSlab:      the plane is a slab of depth depth_m; eps_s = parcel volume / (dx dy depth).
//  kMonolayer: Eq. (28)-(29): 2D area fraction of the particle disks, converted to 3D.
enum class DepthModel { kSlab, kMonolayer };
// What parcels.inflow_rate counts.
enum class InflowCounts { kParcels, kRealParticles };

// The measuring window of a probe (docs/analysis.md, "Probes"): what an optical-fibre or
// capacitance probe sees of the flow.
enum class ProbeWindow {
  kCell,       // the grid cell that contains (x_m, y_m)
  kRectangle,  // width_m x height_m centred on (x_m, y_m)
  kDisc,       // a disc of radius_m centred on (x_m, y_m)
};

// How a probe turns the window's deposited solids into one sample.
enum class ProbeAveraging {
  kSampleInterval,  // box-car: every step's window solids, time-weighted over the sample interval
  kInstantaneous,   // the window's solids at the step that takes the sample
};

struct Probe {
  std::string name;  // label used in results
  double x_m = 0;    // lateral position [m]
  double y_m = 0;    // height [m]
  ProbeWindow window = ProbeWindow::kCell;
  double width_m = 0;   // kRectangle: window width [m]
  double height_m = 0;  // kRectangle: window height [m]
  double radius_m = 0;  // kDisc: window radius [m]
  ProbeAveraging averaging = ProbeAveraging::kSampleInterval;
};

struct ModelSwitches {
  bool gas_solve = true;  // solve Eq. (6)-(9); off: gas frozen (still or uniform)
  bool les = true;        // Eq. (11) subgrid viscosity
  bool rotation = true;   // Eq. (17) and the rotation terms of Eq. (20)-(21)
  CollisionScheme collisions = CollisionScheme::kModifiedNanbu;
  bool radial_distribution = true;  // g0 of Eq. (3); off: g0 = 1
  bool two_way_coupling = true;     // S_p-g of Eq. (10) acts on the gas
  WallRestitution wall_restitution = WallRestitution::kImpactAngle;
  DragIntegration drag_integration = DragIntegration::kExponential;
  // models.unguarded_stability_study: the step guards are lifted for a stability study. The gas
  // solver then skips its CFL / viscous step check (as GasSolverOptions::enforce_step_limits =
  // false), the DSMC does not sub-cycle (as DsmcSettings::subcycling = false), and the
  // single-parcel scene stops a parcel faster than its speed bound (the validator's drag step rule
  // no longer does). Divergence checks stay on.
  bool unguarded_stability_study = false;
};

// One switch that models.auto chose because the case left it unset (casespec::ToSolverParams).
struct AutoModelChoice {
  std::string model;  // "collisions", "g0", "rotation", "LES", "two-way coupling"
  bool on = false;    // the setting chosen
  double effect = 0;  // estimated relative effect of dropping the sub-model [-]
};

// Record of models.auto: the tolerance and what it chose. The solver never reads it; `riser
// validate` prints it.
struct ModelsAutoRecord {
  double tolerance = 0;                 // models.auto_tolerance; 0: models.auto is off
  std::vector<AutoModelChoice> chosen;  // one per switch models.auto decided, in report order
};

struct CaseParams {
  std::string name;
  Scene scene = Scene::kRiser;
  std::uint64_t seed = 0;

  // Geometry and grid.
  double width_m = 0;   // riser width (x) [m]
  double height_m = 0;  // riser height (y) [m]
  DepthModel depth_model = DepthModel::kSlab;
  double depth_m = 0;  // slab depth [m] (kSlab); the particle diameter for kMonolayer
  int nx = 0;
  int ny = 0;
  int subcells_x = 1;  // collision sub-cells per cell in x
  int subcells_y = 1;  // collision sub-cells per cell in y

  // Gas.
  double rho_g = 0;                 // density [kg/m^3]
  double mu_g = 0;                  // laminar viscosity [Pa s]
  double superficial_velocity = 0;  // U_g [m/s]
  double outlet_pressure_pa = 0;    // [Pa]
  double temperature_k = 0;         // [K]
  double les_cv = 0;                // C_v of Eq. (11) [-]
  double gravity = 9.81;            // [m/s^2], acts in -y

  // Particles.
  double d_p = 0;           // diameter [m]
  double rho_s = 0;         // density [kg/m^3]
  double e_pp = 0;          // particle-particle normal restitution [-]
  double e_pw = 0;          // particle-wall normal restitution (constant law) [-]
  double e_pw_t = 0;        // particle-wall tangential restitution (constant law) [-]
  double beta0 = 0;         // tangential restitution of the three-parameter model [-]
  double mu_f = 0;          // friction coefficient [-]
  double eps_s_max = 0.63;  // maximum packing, Eq. (3) [-]

  // Parcels.
  double real_per_parcel = 1;       // real particles represented by one parcel
  double inflow_parcels_per_s = 0;  // parcels injected per second (after resolving InflowCounts)
  double inlet_velocity = 0;        // vertical velocity of injected parcels [m/s]

  // Time.
  double end_time_s = 0;
  bool adaptive_dt = true;
  double fixed_dt_s = 0;  // used when !adaptive_dt
  double cfl = 0.5;       // target convective CFL number (adaptive)
  double dt_min_s = 0;
  double dt_max_s = 0;
  double sample_rate_hz = 0;
  double averaging_start_s = 0;

  std::vector<Probe> probes;

  // Output.
  double snapshot_interval_s = 0;  // 0: no snapshots
  int tracked_parcels = 0;

  // Scene initial states.
  double box_eps_s = 0;    // periodic box: solids fraction [-]
  double box_theta = 0;    // periodic box: initial granular temperature [m^2/s^2]
  double release_x_m = 0;  // single parcel: start position
  double release_y_m = 0;
  double release_u = 0;  // single parcel: start velocity [m/s]
  double release_v = 0;

  ModelSwitches models;          // resolved: explicit, else models.auto's pick, else scene default
  ModelsAutoRecord models_auto;  // what models.auto chose (empty when it is off)
};

}  // namespace riser::solver
