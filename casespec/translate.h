// The one translation from the protobuf case to the solver's plain struct: applies the documented
// defaults (scene defaults for unset model switches, 0.63 packing, 9.81 gravity, default probes).
// Call it on a validated case; it does not re-check ranges. With models.auto_tolerance in (0, 1)
// the switches the case leaves unset are chosen by models.auto (casespec/submodels.h) and recorded
// in CaseParams::models_auto; a tolerance outside (0, 1) is ignored here and refused by Validate.
#pragma once

#include "casespec/submodels.h"
#include "riser/v1/case.pb.h"
#include "solver/case_params.h"

namespace riser::casespec {

// Default C_v of Eq. (11) when gas.les_cv is 0 (see docs/gas.md for its source).
inline constexpr double kDefaultLesCv = 0.05;

solver::CaseParams ToSolverParams(const riser::v1::Case& c);

// The model switches a scene uses when the case leaves them unset.
solver::ModelSwitches SceneDefaultModels(riser::v1::Scene scene);

// The sub-model switches the case sets explicitly (models.auto keeps them).
ExplicitModels ExplicitSwitches(const riser::v1::Case& c);

}  // namespace riser::casespec
