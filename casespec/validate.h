// Validation of a riser.v1.Case: a range check on every field the scene uses and the cross-field
// rules (sub-cells fit the grid, restitution in [0, 1], averaging before the end, probes inside the
// domain, dt against the CFL estimate, inlet concentration below packing, ...). Every violation
// names the field path, the value, the rule and why, e.g.
//   particles.diameter_m = -0.0001: must be > 0 (a particle has a positive size)
#pragma once

#include <set>
#include <string>
#include <vector>

#include "riser/v1/case.pb.h"

namespace riser::casespec {

struct Violation {
  std::string rule_id;           // stable identifier of the rule, e.g. "particles.diameter_m.range"
  std::string path;              // field path, e.g. "particles.diameter_m"
  std::string value;             // the offending value as text
  std::string rule;              // e.g. "must be > 0"
  std::string why;               // the reason for the rule
  std::string ToString() const;  // "path = value: rule (why)"
};

// The step-limit rules: the explicit Euler drag step, the fixed step's CFL number and the adaptive
// CFL target above 1. With models.unguarded_stability_study they are warnings, not errors.
bool IsStepLimitRule(const std::string& rule_id);

// All violations of the case (empty when valid). When evaluated is given, the ids of every rule
// the validator checked for this case are added to it (tests use this to prove that every rule has
// a failing example). With models.unguarded_stability_study = true, violations of the step-limit
// rules are not returned; they go to warnings when it is given (and are dropped otherwise).
std::vector<Violation> Validate(const riser::v1::Case& c,
                                std::set<std::string>* evaluated = nullptr,
                                std::vector<Violation>* warnings = nullptr);

}  // namespace riser::casespec
