#include <cstdio>
#include <ostream>
#include <vector>

#include "casespec/case_file.h"
#include "casespec/derived.h"
#include "casespec/translate.h"
#include "casespec/validate.h"
#include "client/commands.h"
#include "client/json.h"

namespace riser::client {
namespace {

const char* OnOff(bool b) { return b ? "on" : "off"; }

const char* CollisionName(solver::CollisionScheme s) {
  switch (s) {
    case solver::CollisionScheme::kNone:
      return "none";
    case solver::CollisionScheme::kModifiedNanbu:
      return "modified Nanbu";
    case solver::CollisionScheme::kNtc:
      return "NTC";
  }
  return "?";
}

}  // namespace

int RunValidate(const std::string& case_path, const std::vector<std::string>& overrides, bool json,
                std::ostream& out, std::ostream& err) {
  const auto read = casespec::ReadCaseWithOverrides(case_path, overrides);
  if (!read.ok()) {
    for (const auto& e : read.errors) err << e.ToString() << "\n";
    err << case_path << ": " << read.errors.size() << " error(s) reading the case\n";
    return kExitBadInput;
  }
  std::vector<casespec::Violation> warnings;  // step limits waived by a stability study
  const auto violations = casespec::Validate(read.value, nullptr, &warnings);
  if (json) {
    auto list = [&](const std::vector<casespec::Violation>& vs) {
      for (std::size_t k = 0; k < vs.size(); ++k) {
        const auto& v = vs[k];
        out << (k ? ", " : "") << "{\"rule\": \"" << JsonEscape(v.rule_id) << "\", \"path\": \""
            << JsonEscape(v.path) << "\", \"value\": \"" << JsonEscape(v.value)
            << "\", \"message\": \"" << JsonEscape(v.ToString()) << "\"}";
      }
    };
    out << "{\"case\": \"" << JsonEscape(case_path)
        << "\", \"valid\": " << (violations.empty() ? "true" : "false") << ", \"errors\": [";
    list(violations);
    out << "], \"warnings\": [";
    list(warnings);
    out << "]}\n";
    return violations.empty() ? kExitOk : kExitBadInput;
  }
  if (!violations.empty()) {
    for (const auto& v : warnings) {
      err << case_path << ": warning: " << v.rule_id << ": " << v.ToString() << "\n";
    }
    for (const auto& v : violations) err << case_path << ": " << v.ToString() << "\n";
    err << case_path << ": " << violations.size() << " error(s); the case is not valid\n";
    return kExitBadInput;
  }
  const auto params = casespec::ToSolverParams(read.value);
  const auto& m = params.models;
  out << case_path << ": valid " << riser::v1::Scene_Name(read.value.scene()) << " case '"
      << params.name << "'\n";
  if (params.models.unguarded_stability_study) {
    out << "stability study (models.unguarded_stability_study): step guards off, "
        << warnings.size() << " step-limit warning(s)\n";
    for (const auto& v : warnings) out << "warning: " << v.rule_id << ": " << v.ToString() << "\n";
  }
  out << "models: gas " << OnOff(m.gas_solve) << ", LES " << OnOff(m.les) << ", rotation "
      << OnOff(m.rotation) << ", collisions " << CollisionName(m.collisions) << ", g0 "
      << OnOff(m.radial_distribution) << ", two-way coupling " << OnOff(m.two_way_coupling)
      << ", wall law "
      << (m.wall_restitution == solver::WallRestitution::kImpactAngle ? "impact angle (Eq. 31)"
                                                                      : "constant")
      << ", drag integration "
      << (m.drag_integration == solver::DragIntegration::kExponential ? "exponential"
                                                                      : "explicit Euler")
      << "\n";
  if (!params.probes.empty()) {
    out << "probes:";
    for (const auto& pr : params.probes)
      out << " " << pr.name << "(" << pr.x_m << "," << pr.y_m << ")";
    out << "\n";
  }
  const auto derived = casespec::Derive(params);
  out << casespec::FormatDerived(params, derived);
  const double tol = params.models_auto.tolerance > 0 ? params.models_auto.tolerance
                                                      : casespec::kDefaultReportTolerance;
  out << casespec::FormatSubModels(params, casespec::AssessSubModels(params, derived),
                                   casespec::ExplicitSwitches(read.value), tol);
  return kExitOk;
}

}  // namespace riser::client
