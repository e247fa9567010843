// Which sub-models a case needs: for each switchable sub-model of the case's scene (collisions,
// g0, rotation, LES, two-way coupling) the governing dimensionless number from the derived
// quantities, an estimate of the relative effect that dropping it has on the quantity users care
// about (time-mean eps_s profile in the riser, cooling rate in the box, velocity profile in the gas
// channel), and models.auto, which switches off every unset sub-model whose estimated effect is
// below a tolerance (docs/submodels.md). The estimates are order-of-magnitude physics, stated and
// derived in submodels.cpp; they are checked against, not fitted to, the measured speed-accuracy
// table (docs/submodels.md: they rank the sub-models as measured and lie above the resolved
// effects).
#pragma once

#include <string>
#include <vector>

#include "casespec/derived.h"
#include "solver/case_params.h"

namespace riser::casespec {

enum class SubModel { kCollisions, kRadialDistribution, kRotation, kLes, kTwoWayCoupling };

// The tolerance `riser validate` shows models.auto's picks at when the case sets none.
inline constexpr double kDefaultReportTolerance = 0.05;

struct SubModelEstimate {
  SubModel model = SubModel::kCollisions;
  std::string name;           // "collisions", "g0", "rotation", "LES", "two-way coupling"
  std::string number_symbol;  // governing number, e.g. "N_c = nu_c tau_p"
  double number_dilute = 0;   // at the dilute state (riser: dilute estimate of eps_s)
  double number_dense = 0;    // at the dense state (riser: the entering stream; box: box_eps_s)
  double effect_dilute = 0;   // estimated relative effect of dropping it, dilute state [-]
  double effect_dense = 0;    // the same at the dense state [-]
  double effect = 0;          // max of the two: the verdict's number [-]
  bool needed(double tolerance) const { return effect >= tolerance; }
};

struct SubModelReport {
  std::string quantity;                      // the result the effects are relative to
  std::string reference_time_name;           // what T_ref is, e.g. "drag relaxation time tau_p"
  double reference_time_s = 0;               // T_ref: the time collisions compete with drag in
  double eps_dilute = 0, eps_dense = 0;      // solids fractions the two states are taken at [-]
  double g0_dilute = 1, g0_dense = 1;        // Eq. (3) there (always with g0, the full model)
  double nu_dilute_hz = 0, nu_dense_hz = 0;  // collision frequency per particle n pi d^2 g0 |g|
  double collision_probability_dilute = 0;   // nu dt: the DSMC guard sub-cycles above 0.5
  double collision_probability_dense = 0;
  double stokes_number = 0;                 // tau_p U_g / W (riser)
  double filter_stokes_number = 0;          // tau_p U_g / Delta: particle response at the LES scale
  double eddy_viscosity_ratio = 0;          // nu_t / nu with |S| ~ U_g / W
  double mass_loading_dense = 0;            // eps_s rho_s / ((1 - eps_s) rho_g) at eps_dense
  std::vector<SubModelEstimate> estimates;  // only the sub-models that act in the scene
};

// The switches a case sets explicitly (models.auto never changes them).
struct ExplicitModels {
  bool collisions = false;
  bool radial_distribution = false;
  bool rotation = false;
  bool les = false;
  bool two_way_coupling = false;
  bool Has(SubModel m) const;
};

// The assessment of every switchable sub-model acting in p's scene, from Derive(p). The estimates
// are for the full model (g0 on) whatever p.models says; only p.models.gas_solve (which decides
// whether LES and two-way coupling act at all) is read.
SubModelReport AssessSubModels(const solver::CaseParams& p, const Derived& d);

// Whether sub-model m is on in switches s.
bool IsOn(const solver::ModelSwitches& s, SubModel m);

// models.auto at `tolerance`: every sub-model of the report that `explicit_set` does not hold is
// switched on (the scene's scheme) when its estimated effect is >= tolerance and off otherwise;
// g0 and rotation act only through collisions, so they go off (effect 0) when collisions end up
// off. Records each choice in record (tolerance included).
void ApplyModelsAuto(const SubModelReport& r, const ExplicitModels& explicit_set, double tolerance,
                     solver::ModelSwitches* models, solver::ModelsAutoRecord* record);

// The "sub-models" section of `riser validate`: the numbers, one line per sub-model with its
// number, estimated effect, its setting in the case and models.auto's pick at `tolerance` (the
// case's models.auto_tolerance, or kDefaultReportTolerance).
std::string FormatSubModels(const solver::CaseParams& p, const SubModelReport& r,
                            const ExplicitModels& explicit_set, double tolerance);

}  // namespace riser::casespec
