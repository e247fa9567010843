#include "server/ensemble_plan.h"

#include <algorithm>
#include <set>

#include "casespec/case_file.h"
#include "casespec/run_seed.h"
#include "casespec/validate.h"
#include "rpc/file_transfer.h"
#include "store/run_ids.h"

namespace riser::server {

namespace {

grpc::Status Invalid(const std::string& msg) {
  return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, msg);
}

// The bounds of a resolved case: its description, its probes and its canonical text.
grpc::Status CheckCaseBounds(const riser::v1::Case& c) {
  if (c.description().size() > kMaxDescriptionBytes) {
    return Invalid("case.description: " + std::to_string(c.description().size()) +
                   " bytes: must be at most " + std::to_string(kMaxDescriptionBytes));
  }
  if (c.probes_size() > kMaxProbes) {
    return Invalid("case.probes: " + std::to_string(c.probes_size()) + " probes: must be at most " +
                   std::to_string(kMaxProbes));
  }
  const std::size_t bytes = casespec::CanonicalText(c).size();
  if (bytes > kMaxCaseTextBytes) {
    return Invalid("case: " + std::to_string(bytes) +
                   " bytes of canonical text after the overrides: must be at most " +
                   std::to_string(kMaxCaseTextBytes));
  }
  return grpc::Status::OK;
}

// Reads `text` (an ensemble's canonical case text) into `out` and applies the sweep values in
// order; every problem is appended to `errors`. False when the text does not read back.
bool ReadPoint(const std::string& text, const std::vector<store::SweepValue>& values,
               riser::v1::Case* out, std::vector<std::string>* errors) {
  const auto read = casespec::ParseCaseText(text, "case");
  if (!read.ok()) {
    for (const auto& e : read.errors) errors->push_back(e.ToString());
    return false;
  }
  *out = read.value;
  for (const auto& v : values) {
    for (const auto& e : casespec::ApplyOverride(*out, v.path + "=" + v.value)) {
      errors->push_back(e.ToString());
    }
  }
  return true;
}

}  // namespace

grpc::Status ResolveCase(const riser::v1::Case* message, const std::string* text,
                         const google::protobuf::RepeatedPtrField<std::string>& overrides,
                         riser::v1::Case* out) {
  if (message) {
    *out = *message;
  } else if (text) {
    if (text->size() > kMaxCaseTextBytes) {
      return Invalid("case_textproto: " + std::to_string(text->size()) +
                     " bytes: must be at most " + std::to_string(kMaxCaseTextBytes));
    }
    const auto read = casespec::ParseCaseText(*text, "case_textproto");
    if (!read.ok()) {
      std::string msg;
      for (const auto& e : read.errors) msg += e.ToString() + "\n";
      return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, msg);
    }
    *out = read.value;
  } else {
    return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT,
                        "source: give the case as `case` or as `case_textproto`");
  }
  std::string override_errors;
  for (const auto& o : overrides) {
    for (const auto& e : casespec::ApplyOverride(*out, o)) override_errors += e.ToString() + "\n";
  }
  if (!override_errors.empty()) {
    return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, override_errors);
  }
  return CheckCaseBounds(*out);
}

grpc::Status PointCase(const std::string& ensemble_case_text,
                       const std::vector<store::SweepValue>& values, riser::v1::Case* out) {
  std::vector<std::string> errors;
  ReadPoint(ensemble_case_text, values, out, &errors);
  if (errors.empty()) return grpc::Status::OK;
  std::string msg;
  for (const auto& e : errors) msg += e + "\n";
  return Invalid(msg);
}

std::string RunCaseText(riser::v1::Case point_case, std::uint64_t seed) {
  point_case.set_seed(seed);
  return casespec::CanonicalText(point_case);
}

grpc::Status LeaseCaseText(const store::LeaseGrant& grant, std::string* text) {
  const std::string run = store::RunName(grant.run_id);
  if (!grant.case_text.empty()) {
    *text = grant.case_text;
  } else {
    riser::v1::Case c;
    if (grpc::Status st = PointCase(grant.ensemble_case_text, grant.sweep, &c); !st.ok()) {
      return grpc::Status(grpc::StatusCode::INTERNAL,
                          run + ": the ensemble's case no longer resolves: " + st.error_message());
    }
    *text = RunCaseText(std::move(c), grant.seed);
  }
  const std::string sha = rpc::Sha256Hex(*text);
  if (sha != grant.case_sha256) {
    return grpc::Status(grpc::StatusCode::INTERNAL, run + ": the resolved case hashes to " + sha +
                                                        ", the run was submitted " +
                                                        "with case_sha256 " + grant.case_sha256);
  }
  return grpc::Status::OK;
}

std::vector<store::SweepValue> SweepPointValues(const std::vector<store::SweepAxis>& axes,
                                                std::uint32_t k) {
  std::vector<store::SweepValue> out(axes.size());
  for (std::size_t a = axes.size(); a-- > 0;) {
    const auto n = static_cast<std::uint32_t>(axes[a].values.size());
    out[a] = {axes[a].path, n ? axes[a].values[k % n] : ""};
    if (n) k /= n;
  }
  return out;
}

namespace {

std::string PointLabel(std::uint32_t k, const std::vector<store::SweepValue>& values) {
  if (values.empty()) return "";
  std::string s = "sweep point " + std::to_string(k) + " (";
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (i) s += ", ";
    s += values[i].path + "=" + values[i].value;
  }
  return s + "): ";
}

}  // namespace

grpc::Status PlanEnsemble(const riser::v1::SubmitEnsembleRequest& request,
                          store::NewEnsemble* out) {
  riser::v1::Case base;
  const bool has_text = request.source_case() == riser::v1::SubmitEnsembleRequest::kCaseTextproto;
  grpc::Status st =
      ResolveCase(request.has_case_() ? &request.case_() : nullptr,
                  has_text ? &request.case_textproto() : nullptr, request.overrides(), &base);
  if (!st.ok()) return st;

  std::vector<std::string> problems;  // request-level problems, each "field = value: rule"
  std::vector<std::uint64_t> seeds;
  switch (request.seeds_case()) {
    case riser::v1::SubmitEnsembleRequest::kSeedCount:
      if (request.seed_count() == 0) {
        problems.push_back("seed_count = 0: must be >= 1");
      } else if (request.seed_count() > kMaxRunsPerEnsemble) {
        problems.push_back("seed_count = " + std::to_string(request.seed_count()) +
                           ": must be at most " + std::to_string(kMaxRunsPerEnsemble));
      } else {
        for (std::uint32_t i = 0; i < request.seed_count(); ++i) {
          seeds.push_back(casespec::DeriveRunSeed(base.seed(), i));
        }
      }
      break;
    case riser::v1::SubmitEnsembleRequest::kSeedList: {
      const auto& list = request.seed_list().seeds();
      if (list.empty()) problems.push_back("seed_list: must hold at least one seed");
      if (static_cast<std::uint32_t>(list.size()) > kMaxRunsPerEnsemble) {
        problems.push_back("seed_list: " + std::to_string(list.size()) +
                           " seeds: must be at most " + std::to_string(kMaxRunsPerEnsemble));
        break;
      }
      std::set<std::uint64_t> seen;
      for (int i = 0; i < list.size(); ++i) {
        if (!seen.insert(list[i]).second) {
          problems.push_back("seed_list.seeds[" + std::to_string(i) +
                             "] = " + std::to_string(list[i]) +
                             ": repeats an earlier seed (runs with one seed give one result)");
        }
        seeds.push_back(list[i]);
      }
      break;
    }
    case riser::v1::SubmitEnsembleRequest::SEEDS_NOT_SET:
      seeds.push_back(casespec::DeriveRunSeed(base.seed(), 0));
      break;
  }
  const std::uint32_t max_attempts =
      request.max_attempts() == 0 ? kDefaultMaxAttempts : request.max_attempts();
  if (max_attempts > kMaxAttemptsLimit) {
    problems.push_back("max_attempts = " + std::to_string(request.max_attempts()) +
                       ": must be at most " + std::to_string(kMaxAttemptsLimit));
  }
  if (request.label().size() > kMaxLabelBytes) {
    problems.push_back("label: " + std::to_string(request.label().size()) +
                       " bytes: must be at most " + std::to_string(kMaxLabelBytes));
  }
  if (request.idempotency_key().size() > kMaxIdempotencyKeyBytes) {
    problems.push_back("idempotency_key: " + std::to_string(request.idempotency_key().size()) +
                       " bytes: must be at most " + std::to_string(kMaxIdempotencyKeyBytes));
  }
  std::vector<store::SweepAxis> axes;
  std::uint64_t points = 1;
  std::set<std::string> paths;
  for (int a = 0; a < request.sweep_size(); ++a) {
    const auto& ax = request.sweep(a);
    const std::string where = "sweep[" + std::to_string(a) + "]";
    if (ax.path().empty()) {
      problems.push_back(where + ".path is empty: name a field as in --set, e.g. grid.nx");
      continue;
    }
    if (ax.path() == "seed") {
      problems.push_back(where + ".path = seed: the seed is set per run by seed_count/seed_list");
    }
    if (!paths.insert(ax.path()).second) {
      problems.push_back(where + ".path = " + ax.path() + ": the path appears in two axes");
    }
    if (ax.values().empty()) {
      problems.push_back(where + " (" + ax.path() + "): must have at least one value");
      continue;
    }
    axes.push_back({ax.path(), {ax.values().begin(), ax.values().end()}});
    points *= static_cast<std::uint64_t>(ax.values_size());
    if (points > kMaxRunsPerEnsemble) break;
  }
  const std::uint64_t runs = points * std::max<std::size_t>(seeds.size(), 1);
  const std::string base_text = casespec::CanonicalText(base);
  if (runs > kMaxRunsPerEnsemble) {
    problems.push_back("the ensemble has " + std::to_string(points) + " sweep points x " +
                       std::to_string(seeds.size()) + " seeds: must be at most " +
                       std::to_string(kMaxRunsPerEnsemble) + " runs");
  } else if (runs * base_text.size() > kMaxResolvedBytesPerEnsemble) {
    problems.push_back("the ensemble has " + std::to_string(runs) + " runs x " +
                       std::to_string(base_text.size()) +
                       " bytes of case text = " + std::to_string(runs * base_text.size()) +
                       " bytes: must be at most " + std::to_string(kMaxResolvedBytesPerEnsemble) +
                       " (fewer seeds or sweep points, or a smaller case)");
  }
  if (!problems.empty()) {
    std::string msg = "the submission is invalid:\n";
    for (const auto& p : problems) msg += p + "\n";
    return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, msg);
  }

  // Every sweep point is resolved (from the canonical text, as when a run is leased) and validated
  // before anything is queued; the runs' hashes are worked out on the way, one text at a time.
  out->runs.clear();
  riser::v1::ValidateCaseResponse details;
  std::string msg;
  std::size_t count = 0;
  for (std::uint32_t k = 0; k < points; ++k) {
    const auto values = SweepPointValues(axes, k);
    const std::string label = PointLabel(k, values);
    riser::v1::Case c;
    std::vector<std::string> errors;
    if (!ReadPoint(base_text, values, &c, &errors) || !errors.empty()) {
      for (const auto& e : errors) msg += label + e + "\n";
      count += errors.size();
      continue;
    }
    if (grpc::Status bounded = CheckCaseBounds(c); !bounded.ok()) {  // a swept description, say
      msg += label + bounded.error_message() + "\n";
      ++count;
      continue;
    }
    for (const auto& v : casespec::Validate(c)) {
      auto* out_v = details.add_violations();
      out_v->set_rule_id(v.rule_id);
      out_v->set_path(v.path);
      out_v->set_value(v.value);
      out_v->set_message(label + v.ToString());
      msg += out_v->message() + "\n";
      ++count;
    }
    for (std::uint32_t i = 0; i < seeds.size() && count == 0; ++i) {
      store::NewRun r;
      r.sweep_point = k;
      r.seed_index = i;
      r.seed = seeds[i];
      r.sweep = values;
      r.case_sha256 = rpc::Sha256Hex(RunCaseText(c, seeds[i]));
      out->runs.push_back(std::move(r));
    }
  }
  if (count) {
    out->runs.clear();
    details.set_valid(false);
    details.set_case_sha256(casespec::CaseSha256(base));
    return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT,
                        "the case is invalid (" + std::to_string(count) +
                            (count == 1 ? " problem" : " problems") + "), nothing queued:\n" + msg,
                        details.SerializeAsString());
  }

  out->label = request.label();
  out->case_name = base.name();
  out->case_text = base_text;
  out->case_sha256 = casespec::CaseSha256(base);
  out->sweep = axes;
  out->seed_count = static_cast<std::uint32_t>(seeds.size());
  out->sweep_points = static_cast<std::uint32_t>(points);
  out->max_attempts = max_attempts;
  out->idempotency_key = request.idempotency_key();
  return grpc::Status::OK;
}

}  // namespace riser::server
