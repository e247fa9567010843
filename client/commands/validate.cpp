#include <cstdio>
#include <ostream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "casespec/case_file.h"
#include "casespec/derived.h"
#include "casespec/translate.h"
#include "casespec/validate.h"
#include "client/command_list.h"
#include "client/commands/validate.h"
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

// One error or warning as --json lists it; a text warning is its message.
struct Entry {
  std::string rule_id;
  std::string path;
  std::string value;
  std::string message;
};

std::string TwoDigits(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2g", v);
  return buf;
}

// One warning per probe of a valid RISER case whose sample rests on fewer than kMinProbeParcels
// parcels (casespec::EstimateProbes).
std::vector<Entry> CountingNoiseWarnings(const riser::v1::Case& c, const solver::CaseParams& params,
                                         const casespec::Derived& derived) {
  std::vector<Entry> out;
  const auto estimates = casespec::EstimateProbes(params, derived);
  // With REAL_PARTICLES_PER_S a lighter parcel means more parcels at the same solids flow; with
  // PARCELS_PER_S the parcel rate has to rise with it.
  const std::string more_parcels =
      c.parcels().inflow_counts() == riser::v1::REAL_PARTICLES_PER_S
          ? "lower parcels.real_per_parcel"
          : "lower parcels.real_per_parcel and raise parcels.inflow_rate by the same factor";
  for (std::size_t k = 0; k < estimates.size(); ++k) {
    const auto& e = estimates[k];
    if (e.effective_parcels >= casespec::kMinProbeParcels) continue;
    const bool box_car = params.probes[k].averaging == solver::ProbeAveraging::kSampleInterval;
    Entry w;
    w.rule_id = "probes.counting_noise";
    w.path = c.probes_size() > 0 ? "probes[" + std::to_string(k) + "]" : "probes";
    w.value = TwoDigits(e.effective_parcels);
    w.message = "probe " + e.name + " will measure counting noise: about " + w.value +
                " parcels per sample; widen the window, " + more_parcels +
                (box_car ? " or average longer (a lower time.sample_rate_hz)"
                         : " or average over the sample interval (averaging SAMPLE_INTERVAL)");
    out.push_back(std::move(w));
  }
  return out;
}

// "name(x,y)", with the window when it is not the cell and "instantaneous" when it is not averaged.
std::string ProbeLabel(const solver::Probe& pr) {
  std::ostringstream s;
  s << pr.name << "(" << pr.x_m << "," << pr.y_m;
  if (pr.window == solver::ProbeWindow::kRectangle) {
    s << "; " << pr.width_m << " x " << pr.height_m << " m";
  } else if (pr.window == solver::ProbeWindow::kDisc) {
    s << "; radius " << pr.radius_m << " m";
  }
  if (pr.averaging == solver::ProbeAveraging::kInstantaneous) s << "; instantaneous";
  s << ")";
  return s.str();
}

void PrintEntries(const std::vector<Entry>& ws, std::ostream& out) {
  for (std::size_t k = 0; k < ws.size(); ++k) {
    const auto& w = ws[k];
    out << (k ? ", " : "") << "{\"rule\": \"" << JsonEscape(w.rule_id) << "\", \"path\": \""
        << JsonEscape(w.path) << "\", \"value\": \"" << JsonEscape(w.value) << "\", \"message\": \""
        << JsonEscape(w.message) << "\"}";
  }
}

std::vector<Entry> AsEntries(const std::vector<casespec::Violation>& vs) {
  std::vector<Entry> ws;
  for (const auto& v : vs) ws.push_back({v.rule_id, v.path, v.value, v.ToString()});
  return ws;
}

// --json: the case, whether it is valid, its errors and its warnings (the step-limit warnings,
// then the probes' counting noise).
void PrintJson(const std::string& case_path, const std::vector<casespec::Violation>& violations,
               const std::vector<casespec::Violation>& warnings, const std::vector<Entry>& noise,
               std::ostream& out) {
  std::vector<Entry> all_warnings = AsEntries(warnings);
  all_warnings.insert(all_warnings.end(), noise.begin(), noise.end());
  out << "{\"case\": \"" << JsonEscape(case_path)
      << "\", \"valid\": " << (violations.empty() ? "true" : "false") << ", \"errors\": [";
  PrintEntries(AsEntries(violations), out);
  out << "], \"warnings\": [";
  PrintEntries(all_warnings, out);
  out << "]}\n";
}

// The "models: ..." line of a valid case.
void PrintModels(const solver::ModelSwitches& m, std::ostream& out) {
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
  const auto params = casespec::ToSolverParams(read.value);  // as Validate, also of a bad case
  // The estimates, and the probes' counting noise from them, need a valid case.
  casespec::Derived derived;
  std::vector<Entry> noise;
  if (violations.empty()) {
    derived = casespec::Derive(params);
    noise = CountingNoiseWarnings(read.value, params, derived);
  }
  if (json) {
    PrintJson(case_path, violations, warnings, noise, out);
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
  const auto& m = params.models;
  out << case_path << ": valid " << riser::v1::Scene_Name(read.value.scene()) << " case '"
      << params.name << "'\n";
  if (params.models.unguarded_stability_study) {
    out << "stability study (models.unguarded_stability_study): step guards off, "
        << warnings.size() << " step-limit warning(s)\n";
    for (const auto& v : warnings) out << "warning: " << v.rule_id << ": " << v.ToString() << "\n";
  }
  PrintModels(m, out);
  if (!params.probes.empty()) {
    out << "probes:";
    for (const auto& pr : params.probes) out << " " << ProbeLabel(pr);
    out << "\n";
  }
  for (const auto& w : noise) out << "warning: " << w.message << "\n";
  out << casespec::FormatDerived(params, derived);
  const double tol = params.models_auto.tolerance > 0 ? params.models_auto.tolerance
                                                      : casespec::kDefaultReportTolerance;
  out << casespec::FormatSubModels(params, casespec::AssessSubModels(params, derived),
                                   casespec::ExplicitSwitches(read.value), tol);
  return kExitOk;
}

namespace {

class ValidateCommand : public Command {
 public:
  void Register(CLI::App& app) override {
    sub_ = app.add_subcommand(
        "validate", "Check a case file; list every error (exit 2) or print derived quantities");
    sub_->add_option("CASE", case_path_, "case file in protobuf text format")->required();
    sub_->add_option("--set", overrides_, "override a scalar field: path.to.field=value")
        ->take_all();
    sub_->add_flag("--json", json_, "machine-readable output");
  }
  int Run(std::ostream& out, std::ostream& err) override {
    return RunValidate(case_path_, overrides_, json_, out, err);
  }

 private:
  std::string case_path_;
  std::vector<std::string> overrides_;
  bool json_ = false;
};

}  // namespace

std::unique_ptr<Command> NewValidateCommand() { return std::make_unique<ValidateCommand>(); }

}  // namespace riser::client
