#include "server/riser_service.h"

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/health_check_service_interface.h>
#include <spdlog/spdlog.h>

#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <optional>
#include <set>
#include <sstream>
#include <stdexcept>

#include "casespec/case_file.h"
#include "casespec/derived.h"
#include "casespec/translate.h"
#include "casespec/validate.h"
#include "server/ensemble_plan.h"
#include "server/file_io.h"
#include "store/ensemble_h5.h"
#include "store/h5_file.h"
#include "store/run_ids.h"

namespace riser::server {

namespace fs = std::filesystem;
using grpc::Status;
using grpc::StatusCode;
namespace v1 = riser::v1;
using store::EnsembleName;
using store::RunName;

namespace {

// HDF5 calls of the server (checking uploads, averaging) go through this one lock. Debian's
// libhdf5 is built thread-safe, which serialises every call on a global lock anyway; our lock
// keeps the server correct on a build without thread safety too.
std::mutex& H5Mutex() {
  static std::mutex mu;
  return mu;
}

Status Invalid(const std::string& msg) { return Status(StatusCode::INVALID_ARGUMENT, msg); }

enum class IdKind { kRun, kEnsemble };

// "run-12" -> 12 (kRun), "ens-3" -> 3 (kEnsemble); the field name and the rule in the error.
Status ParseId(const std::string& text, IdKind kind, const char* field, std::int64_t* out) {
  const bool run = kind == IdKind::kRun;
  const std::string want(run ? store::kRunPrefix : store::kEnsemblePrefix);
  if (text.empty()) return Invalid(std::string(field) + " is empty: give an id like " + want + "1");
  const std::optional<std::int64_t> v =
      run ? store::ParseRunName(text) : store::ParseEnsembleName(text);
  if (!v) {
    return Invalid(std::string(field) + " = '" + text + "': must be " + want +
                   "<n> with n >= 1 (e.g. " + want + "12)");
  }
  *out = *v;
  return Status::OK;
}

Status ParseCursor(const std::string& token, std::int64_t* out) {
  *out = 0;
  if (token.empty()) return Status::OK;
  const char* e = token.data() + token.size();
  if (std::from_chars(token.data(), e, *out).ptr != e || *out < 0) {
    return Invalid("page_token = '" + token + "': not a token from a previous response");
  }
  return Status::OK;
}

// Maps the queue's refusals and failures to gRPC statuses; a SqliteError is INTERNAL (it never
// is SQLITE_BUSY: the queue retries those).
template <typename Fn>
Status Guard(const char* rpc, Fn&& fn) {
  try {
    return fn();
  } catch (const store::QueueError& e) {
    switch (e.kind()) {
      case store::QueueError::Kind::kNotFound:
        return Status(StatusCode::NOT_FOUND, e.what());
      case store::QueueError::Kind::kLeaseLost:
      case store::QueueError::Kind::kFailedPrecondition:
        return Status(StatusCode::FAILED_PRECONDITION, e.what());
      case store::QueueError::Kind::kInvalidArgument:
        return Status(StatusCode::INVALID_ARGUMENT, e.what());
    }
    return Status(StatusCode::INTERNAL, e.what());
  } catch (const std::exception& e) {
    spdlog::error("{}: {}", rpc, e.what());
    return Status(StatusCode::INTERNAL, std::string(rpc) + ": " + e.what());
  }
}

store::Progress FromProto(const v1::Progress& p) {
  store::Progress out;
  out.sim_time_s = std::isfinite(p.sim_time_s()) ? p.sim_time_s() : 0;
  out.end_time_s = std::isfinite(p.end_time_s()) ? p.end_time_s() : 0;
  out.step = p.step();
  out.steps_per_s = std::isfinite(p.steps_per_s()) ? p.steps_per_s() : 0;
  out.eta_s = std::isfinite(p.eta_s()) ? p.eta_s() : 0;
  out.updated_ms = p.updated_unix_ms();
  return out;
}

v1::Run RunMessage(const store::RunRecord& r) {
  v1::Run m;
  m.set_run_id(RunName(r.id));
  m.set_ensemble_id(EnsembleName(r.ensemble_id));
  m.set_index(r.index);
  m.set_sweep_point(r.sweep_point);
  m.set_seed_index(r.seed_index);
  m.set_seed(r.seed);
  for (const auto& s : r.sweep) {
    auto* o = m.add_sweep();
    o->set_path(s.path);
    o->set_value(s.value);
  }
  m.set_state(static_cast<v1::RunState>(static_cast<int>(r.state)));
  m.set_attempts_used(r.attempts_used);
  m.set_max_attempts(r.max_attempts);
  m.set_worker_id(r.worker_id);
  m.set_lease_expires_unix_ms(r.lease_expires_ms);
  auto* p = m.mutable_progress();
  p->set_sim_time_s(r.progress.sim_time_s);
  p->set_end_time_s(r.progress.end_time_s);
  p->set_step(r.progress.step);
  p->set_steps_per_s(r.progress.steps_per_s);
  p->set_eta_s(r.progress.eta_s);
  p->set_updated_unix_ms(r.progress.updated_ms);
  for (const auto& a : r.attempts) {
    auto* o = m.add_attempts();
    o->set_number(a.number);
    o->set_worker_id(a.worker_id);
    o->set_started_unix_ms(a.started_ms);
    o->set_ended_unix_ms(a.ended_ms);
    o->set_outcome(a.outcome);
  }
  m.set_created_unix_ms(r.created_ms);
  m.set_finished_unix_ms(r.finished_ms);
  m.set_error(r.error);
  m.set_case_sha256(r.case_sha256);
  m.set_result_bytes(r.result_bytes);
  m.set_result_sha256(r.result_sha256);
  m.set_cancel_requested(r.cancel_requested);
  return m;
}

Status ValidateMetricName(const std::string& what, const std::string& s, int i) {
  if (s.size() > 128) {
    return Invalid("metrics[" + std::to_string(i) + "]." + what + ": " + std::to_string(s.size()) +
                   " bytes: must be at most 128");
  }
  return Status::OK;
}

}  // namespace

std::string PlaintextWarning(const ServerOptions& options) {
  if (!options.tls_cert_file.empty() || IsLoopbackAddress(options.listen)) return "";
  return "--listen " + options.listen +
         " without TLS (--insecure-plaintext): tokens, cases and results cross the network in "
         "plaintext; use it only on a trusted network, or give --tls-cert and --tls-key";
}

RiserServiceImpl::RiserServiceImpl(store::QueueDb& db, const ServerOptions& options)
    : db_(db),
      options_(options),
      auth_(options.client_tokens, options.worker_tokens, options.insecure_no_auth),
      lease_ms_(static_cast<std::int64_t>(options.lease_seconds) * 1000),
      chunk_bytes_(static_cast<std::size_t>(
          std::max(4096, std::min(1 << 20, options.max_message_bytes - 4096)))) {}

void RiserServiceImpl::Stop() {
  stopping_ = true;
  db_.WakeAll();
}

std::string RiserServiceImpl::RunDir(std::int64_t run_id) const {
  return options_.data_dir + "/runs/" + RunName(run_id);
}

v1::Ensemble RiserServiceImpl::EnsembleMessage(const store::EnsembleRecord& e) {
  v1::Ensemble m;
  m.set_ensemble_id(EnsembleName(e.id));
  m.set_label(e.label);
  m.set_case_name(e.case_name);
  m.set_case_sha256(e.case_sha256);
  m.set_case_textproto(e.case_text);
  for (const auto& a : e.sweep) {
    auto* o = m.add_sweep();
    o->set_path(a.path);
    for (const auto& v : a.values) o->add_values(v);
  }
  m.set_seed_count(e.seed_count);
  m.set_sweep_points(e.sweep_points);
  m.set_created_unix_ms(e.created_ms);
  m.set_queued(e.queued);
  m.set_running(e.running);
  m.set_succeeded(e.succeeded);
  m.set_failed(e.failed);
  m.set_cancelled(e.cancelled);
  m.set_total(e.total);
  m.set_done(e.total == e.succeeded + e.failed + e.cancelled);
  bool average = false;
  for (std::uint32_t k = 0; k < e.sweep_points && !average && e.succeeded; ++k) {
    average = fs::exists(store::EnsembleAveragePath(options_.data_dir, e.id, k));
  }
  m.set_has_average(average);
  return m;
}

// ---------------------------------------------------------------- any role

Status RiserServiceImpl::ValidateCase(grpc::ServerContext* context,
                                      const v1::ValidateCaseRequest* request,
                                      v1::ValidateCaseResponse* response) {
  if (auto st = auth_.Check(*context, Role::kAny, "ValidateCase"); !st.ok()) return st;
  return Guard("ValidateCase", [&] {
    v1::Case c;
    const bool has_text = request->source_case() == v1::ValidateCaseRequest::kCaseTextproto;
    Status st =
        ResolveCase(request->has_case_() ? &request->case_() : nullptr,
                    has_text ? &request->case_textproto() : nullptr, request->overrides(), &c);
    if (!st.ok()) return st;
    const auto violations = casespec::Validate(c);
    response->set_valid(violations.empty());
    for (const auto& v : violations) {
      auto* out = response->add_violations();
      out->set_rule_id(v.rule_id);
      out->set_path(v.path);
      out->set_value(v.value);
      out->set_message(v.ToString());
    }
    response->set_case_sha256(casespec::CaseSha256(c));
    if (violations.empty()) {
      const auto p = casespec::ToSolverParams(c);
      response->set_derived(casespec::FormatDerived(p, casespec::Derive(p)));
    }
    *response->mutable_resolved_case() = c;
    return Status::OK;
  });
}

// ---------------------------------------------------------------- clients

Status RiserServiceImpl::SubmitEnsemble(grpc::ServerContext* context,
                                        const v1::SubmitEnsembleRequest* request,
                                        v1::SubmitEnsembleResponse* response) {
  if (auto st = auth_.Check(*context, Role::kClient, "SubmitEnsemble"); !st.ok()) return st;
  return Guard("SubmitEnsemble", [&] {
    store::NewEnsemble plan;
    if (Status st = PlanEnsemble(*request, &plan); !st.ok()) return st;
    const auto out = db_.Submit(plan);
    response->set_ensemble_id(EnsembleName(out.ensemble_id));
    for (const auto id : out.run_ids) response->add_run_ids(RunName(id));
    response->set_case_sha256(out.case_sha256);
    response->set_existing(out.existing);
    if (!out.existing) {
      spdlog::info("queued {} ({} runs, case {} {})", EnsembleName(out.ensemble_id),
                   out.run_ids.size(), plan.case_name, plan.case_sha256.substr(0, 12));
    }
    return Status::OK;
  });
}

Status RiserServiceImpl::GetRun(grpc::ServerContext* context, const v1::GetRunRequest* request,
                                v1::Run* response) {
  if (auto st = auth_.Check(*context, Role::kClient, "GetRun"); !st.ok()) return st;
  return Guard("GetRun", [&] {
    std::int64_t id = 0;
    if (Status st = ParseId(request->run_id(), IdKind::kRun, "run_id", &id); !st.ok()) return st;
    *response = RunMessage(db_.GetRun(id));
    return Status::OK;
  });
}

Status RiserServiceImpl::GetEnsemble(grpc::ServerContext* context,
                                     const v1::GetEnsembleRequest* request,
                                     v1::Ensemble* response) {
  if (auto st = auth_.Check(*context, Role::kClient, "GetEnsemble"); !st.ok()) return st;
  return Guard("GetEnsemble", [&] {
    std::int64_t id = 0;
    if (Status st = ParseId(request->ensemble_id(), IdKind::kEnsemble, "ensemble_id", &id);
        !st.ok()) {
      return st;
    }
    *response = EnsembleMessage(db_.GetEnsemble(id));
    return Status::OK;
  });
}

Status RiserServiceImpl::ListRuns(grpc::ServerContext* context, const v1::ListRunsRequest* request,
                                  v1::ListRunsResponse* response) {
  if (auto st = auth_.Check(*context, Role::kClient, "ListRuns"); !st.ok()) return st;
  return Guard("ListRuns", [&] {
    store::RunFilter f;
    if (!request->ensemble_id().empty()) {
      if (Status st =
              ParseId(request->ensemble_id(), IdKind::kEnsemble, "ensemble_id", &f.ensemble_id);
          !st.ok()) {
        return st;
      }
    }
    for (int i = 0; i < request->states_size(); ++i) {
      const int s = request->states(i);
      if (s < 1 || s > 6) {
        return Invalid("states[" + std::to_string(i) + "] = " + std::to_string(s) +
                       ": must be a RunState from QUEUED (1) to CANCELLED (6)");
      }
      f.state_mask |= 1u << s;
    }
    f.limit = request->page_size() == 0 ? 100 : std::min(request->page_size(), 1000u);
    if (Status st = ParseCursor(request->page_token(), &f.after_id); !st.ok()) return st;
    const auto page = db_.ListRuns(f);
    for (const auto& r : page.runs) *response->add_runs() = RunMessage(r);
    if (page.next) response->set_next_page_token(std::to_string(page.next));
    return Status::OK;
  });
}

Status RiserServiceImpl::WatchRun(grpc::ServerContext* context, const v1::WatchRunRequest* request,
                                  grpc::ServerWriter<v1::Run>* writer) {
  if (auto st = auth_.Check(*context, Role::kClient, "WatchRun"); !st.ok()) return st;
  return Guard("WatchRun", [&] {
    std::int64_t id = 0;
    if (Status st = ParseId(request->run_id(), IdKind::kRun, "run_id", &id); !st.ok()) return st;
    const auto interval = std::chrono::milliseconds(
        request->min_interval_ms() == 0 ? 500 : std::min(request->min_interval_ms(), 600000u));
    std::string last;
    bool first = true;
    auto last_sent = std::chrono::steady_clock::now();
    while (true) {
      if (context->IsCancelled()) return Status(StatusCode::CANCELLED, "WatchRun: cancelled");
      if (stopping_) return Status(StatusCode::UNAVAILABLE, "WatchRun: the server is stopping");
      if (!first) {
        // At most one message per interval: wait out the rest of it, in slices so that a
        // cancellation or shutdown ends the call promptly.
        const auto due = last_sent + interval;
        if (std::chrono::steady_clock::now() < due) {
          std::this_thread::sleep_until(
              std::min(due, std::chrono::steady_clock::now() + std::chrono::milliseconds(100)));
          continue;
        }
      }
      const std::uint64_t seq = db_.ChangeSeq();
      const v1::Run run = RunMessage(db_.GetRun(id));
      std::string bytes = run.SerializeAsString();
      if (first || bytes != last) {
        if (!writer->Write(run)) return Status(StatusCode::CANCELLED, "WatchRun: client gone");
        last = std::move(bytes);
        last_sent = std::chrono::steady_clock::now();
        first = false;
        if (store::IsTerminal(static_cast<store::RunState>(static_cast<int>(run.state())))) {
          return Status::OK;
        }
      }
      db_.WaitForChange(seq, std::chrono::steady_clock::now() + std::chrono::milliseconds(500));
    }
  });
}

Status RiserServiceImpl::CancelRun(grpc::ServerContext* context,
                                   const v1::CancelRunRequest* request, v1::Run* response) {
  if (auto st = auth_.Check(*context, Role::kClient, "CancelRun"); !st.ok()) return st;
  return Guard("CancelRun", [&] {
    std::int64_t id = 0;
    if (Status st = ParseId(request->run_id(), IdKind::kRun, "run_id", &id); !st.ok()) return st;
    *response = RunMessage(db_.CancelRun(id));
    spdlog::info("cancelled {}", RunName(id));
    return Status::OK;
  });
}

Status RiserServiceImpl::CancelEnsemble(grpc::ServerContext* context,
                                        const v1::CancelEnsembleRequest* request,
                                        v1::Ensemble* response) {
  if (auto st = auth_.Check(*context, Role::kClient, "CancelEnsemble"); !st.ok()) return st;
  return Guard("CancelEnsemble", [&] {
    std::int64_t id = 0;
    if (Status st = ParseId(request->ensemble_id(), IdKind::kEnsemble, "ensemble_id", &id);
        !st.ok()) {
      return st;
    }
    *response = EnsembleMessage(db_.CancelEnsemble(id));
    spdlog::info("cancelled the unfinished runs of {}", EnsembleName(id));
    return Status::OK;
  });
}

Status RiserServiceImpl::QueryMetrics(grpc::ServerContext* context,
                                      const v1::QueryMetricsRequest* request,
                                      v1::QueryMetricsResponse* response) {
  if (auto st = auth_.Check(*context, Role::kClient, "QueryMetrics"); !st.ok()) return st;
  return Guard("QueryMetrics", [&] {
    store::MetricFilter f;
    if (!request->ensemble_id().empty()) {
      if (Status st =
              ParseId(request->ensemble_id(), IdKind::kEnsemble, "ensemble_id", &f.ensemble_id);
          !st.ok()) {
        return st;
      }
    }
    if (!request->run_id().empty()) {
      if (Status st = ParseId(request->run_id(), IdKind::kRun, "run_id", &f.run_id); !st.ok())
        return st;
    }
    f.probe = request->probe();
    f.metric = request->metric();
    if (request->has_sweep_point()) f.sweep_point = request->sweep_point();
    f.limit = request->page_size() == 0 ? 1000 : std::min(request->page_size(), 10000u);
    if (Status st = ParseCursor(request->page_token(), &f.after); !st.ok()) return st;
    const auto page = db_.QueryMetrics(f);
    response->mutable_rows()->Reserve(static_cast<int>(page.rows.size()));
    for (const auto& r : page.rows) {
      auto* o = response->add_rows();
      o->set_run_id(RunName(r.run_id));
      o->set_ensemble_id(EnsembleName(r.ensemble_id));
      o->set_sweep_point(r.sweep_point);
      o->set_seed(r.seed);
      o->set_probe(r.probe);
      o->set_metric(r.metric);
      o->set_value(r.value);
    }
    if (page.next) response->set_next_page_token(std::to_string(page.next));
    return Status::OK;
  });
}

Status RiserServiceImpl::GetEnsembleStats(grpc::ServerContext* context,
                                          const v1::GetEnsembleStatsRequest* request,
                                          v1::EnsembleStats* response) {
  if (auto st = auth_.Check(*context, Role::kClient, "GetEnsembleStats"); !st.ok()) return st;
  return Guard("GetEnsembleStats", [&] {
    std::int64_t id = 0;
    if (Status st = ParseId(request->ensemble_id(), IdKind::kEnsemble, "ensemble_id", &id);
        !st.ok()) {
      return st;
    }
    const auto e = db_.GetEnsemble(id);
    *response->mutable_ensemble() = EnsembleMessage(e);
    for (const auto& s : db_.GetStats(id, request->probe(), request->metric())) {
      auto* o = response->add_stats();
      o->set_sweep_point(s.sweep_point);
      for (const auto& v : SweepPointValues(e.sweep, s.sweep_point)) {
        auto* sv = o->add_sweep();
        sv->set_path(v.path);
        sv->set_value(v.value);
      }
      o->set_probe(s.probe);
      o->set_metric(s.metric);
      o->set_n(s.n);
      o->set_mean(s.mean);
      o->set_stddev(s.stddev);
      o->set_ci95_low(s.ci95_low);
      o->set_ci95_high(s.ci95_high);
    }
    return Status::OK;
  });
}

Status RiserServiceImpl::StreamFile(grpc::ServerContext* context, const std::string& path,
                                    const std::string& sha256,
                                    grpc::ServerWriter<v1::FileChunk>* writer) {
  // The file is opened once: a concurrent rename of a newer version does not mix two files.
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status(StatusCode::INTERNAL, path + ": stored file cannot be read");
  in.seekg(0, std::ios::end);
  const auto total = static_cast<std::uint64_t>(in.tellg());
  std::string hash = sha256;
  if (hash.empty()) {
    Sha256 h;
    in.seekg(0);
    std::string buf(chunk_bytes_, '\0');
    while (in) {
      in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
      h.Update(std::string_view(buf.data(), static_cast<std::size_t>(in.gcount())));
    }
    hash = h.HexDigest();
    in.clear();
  }
  in.seekg(0);
  std::uint64_t offset = 0;
  v1::FileChunk chunk;
  std::string buf(chunk_bytes_, '\0');
  do {
    if (context->IsCancelled()) return Status(StatusCode::CANCELLED, "download cancelled");
    in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    const auto n = static_cast<std::size_t>(in.gcount());
    chunk.set_offset(offset);
    chunk.set_data(buf.data(), n);
    chunk.set_total_bytes(total);
    chunk.set_sha256(hash);
    if (!writer->Write(chunk)) return Status(StatusCode::CANCELLED, "download: client gone");
    offset += n;
  } while (offset < total && in);
  if (offset != total) return Status(StatusCode::INTERNAL, path + ": file shrank while read");
  return Status::OK;
}

Status RiserServiceImpl::DownloadResult(grpc::ServerContext* context,
                                        const v1::DownloadResultRequest* request,
                                        grpc::ServerWriter<v1::FileChunk>* writer) {
  if (auto st = auth_.Check(*context, Role::kClient, "DownloadResult"); !st.ok()) return st;
  return Guard("DownloadResult", [&] {
    if (request->what_case() == v1::DownloadResultRequest::kRunId) {
      std::int64_t id = 0;
      if (Status st = ParseId(request->run_id(), IdKind::kRun, "run_id", &id); !st.ok()) return st;
      const auto r = db_.GetRun(id);
      if (r.state != store::RunState::kSucceeded) {
        return Status(StatusCode::FAILED_PRECONDITION, RunName(id) + " is " +
                                                           store::RunStateName(r.state) +
                                                           ": only a SUCCEEDED run has a result");
      }
      return StreamFile(context, r.result_path, r.result_sha256, writer);
    }
    if (request->what_case() == v1::DownloadResultRequest::kEnsembleId) {
      std::int64_t id = 0;
      if (Status st = ParseId(request->ensemble_id(), IdKind::kEnsemble, "ensemble_id", &id);
          !st.ok()) {
        return st;
      }
      const auto e = db_.GetEnsemble(id);
      if (request->sweep_point() >= e.sweep_points) {
        return Status(StatusCode::NOT_FOUND,
                      EnsembleName(id) + " sweep_point = " +
                          std::to_string(request->sweep_point()) + ": the ensemble has " +
                          std::to_string(e.sweep_points) + " sweep point(s), numbered from 0");
      }
      const std::string path =
          store::EnsembleAveragePath(options_.data_dir, id, request->sweep_point());
      if (!fs::exists(path)) UpdateAverage(id, request->sweep_point());
      if (!fs::exists(path)) {
        return Status(StatusCode::FAILED_PRECONDITION,
                      EnsembleName(id) + " sweep point " + std::to_string(request->sweep_point()) +
                          ": no run has succeeded yet, so there is no average");
      }
      return StreamFile(context, path, "", writer);
    }
    return Invalid("what: give run_id or ensemble_id");
  });
}

// ---------------------------------------------------------------- workers

Status RiserServiceImpl::LeaseRun(grpc::ServerContext* context, const v1::LeaseRunRequest* request,
                                  v1::LeaseRunResponse* response) {
  if (auto st = auth_.Check(*context, Role::kWorker, "LeaseRun"); !st.ok()) return st;
  return Guard("LeaseRun", [&] {
    if (request->worker_id().empty() || request->worker_id().size() > 256) {
      return Invalid("worker_id = '" + request->worker_id().substr(0, 300) +
                     "': must have 1 to 256 characters (e.g. host:pid)");
    }
    const auto deadline = std::chrono::steady_clock::now() +
                          std::chrono::milliseconds(std::min(request->wait_ms(), 30000u));
    while (true) {
      const std::uint64_t seq = db_.ChangeSeq();
      if (auto g = db_.Lease(request->worker_id(), request->threads(), lease_ms_)) {
        std::string case_text;
        if (Status st = LeaseCaseText(*g, &case_text); !st.ok()) {
          // Never run a case other than the one submitted: the run fails for good, with why.
          spdlog::error("{}", st.error_message());
          db_.FailRun(g->run_id, g->lease_token, st.error_message(), false);
          continue;
        }
        response->set_has_run(true);
        auto* l = response->mutable_lease();
        l->set_run_id(RunName(g->run_id));
        l->set_lease_token(g->lease_token);
        l->set_expires_unix_ms(g->expires_ms);
        l->set_attempt(g->attempt);
        l->set_case_textproto(case_text);
        l->set_seed(g->seed);
        l->set_has_checkpoint(g->has_checkpoint);
        l->set_heartbeat_interval_ms(static_cast<std::uint32_t>(lease_ms_ / 3));
        spdlog::info("{} leased to {} (attempt {})", RunName(g->run_id), request->worker_id(),
                     g->attempt);
        return Status::OK;
      }
      const auto now = std::chrono::steady_clock::now();
      if (now >= deadline || stopping_ || context->IsCancelled()) break;
      // Woken by any change (a submission, a requeue); re-checked at least every 250 ms so a
      // cancelled call or a shutdown ends promptly.
      db_.WaitForChange(seq, std::min(deadline, now + std::chrono::milliseconds(250)));
    }
    response->set_has_run(false);
    return Status::OK;
  });
}

Status RiserServiceImpl::Heartbeat(grpc::ServerContext* context,
                                   const v1::HeartbeatRequest* request,
                                   v1::HeartbeatResponse* response) {
  if (auto st = auth_.Check(*context, Role::kWorker, "Heartbeat"); !st.ok()) return st;
  return Guard("Heartbeat", [&] {
    std::int64_t id = 0;
    if (Status st = ParseId(request->run_id(), IdKind::kRun, "run_id", &id); !st.ok()) return st;
    const auto out =
        db_.Heartbeat(id, request->lease_token(), FromProto(request->progress()), lease_ms_);
    response->set_expires_unix_ms(out.expires_ms);
    response->set_cancel(out.cancel);
    return Status::OK;
  });
}

namespace {

// Receives the data messages of an upload into `file`, hashing as it goes; the message type is
// the upload's or the release's.
template <typename Request>
Status ReceiveData(grpc::ServerContext* context, grpc::ServerReader<Request>* reader,
                   StagingFile& file, std::uint64_t expected_bytes, const std::string& sha256,
                   const char* rpc) {
  Sha256 h;
  std::uint64_t received = 0;
  Request msg;
  while (reader->Read(&msg)) {
    if (msg.part_case() != Request::kData) {
      return Invalid(std::string(rpc) +
                     ": a second header after the first message; send the "
                     "header once, then only data");
    }
    received += msg.data().size();
    if (received > expected_bytes) {
      return Invalid(std::string(rpc) + ": received more than the header's " +
                     std::to_string(expected_bytes) + " bytes");
    }
    h.Update(msg.data());
    file.Write(msg.data());
  }
  if (context->IsCancelled())
    return Status(StatusCode::CANCELLED, std::string(rpc) + ": cancelled");
  if (received != expected_bytes) {
    return Status(StatusCode::DATA_LOSS, std::string(rpc) + ": received " +
                                             std::to_string(received) + " bytes, the header says " +
                                             std::to_string(expected_bytes));
  }
  const std::string got = h.HexDigest();
  if (got != sha256) {
    return Status(StatusCode::DATA_LOSS, std::string(rpc) + ": the bytes received hash to " + got +
                                             ", the header says " + sha256);
  }
  file.Close();
  return Status::OK;
}

}  // namespace

Status RiserServiceImpl::UploadResult(grpc::ServerContext* context,
                                      grpc::ServerReader<v1::UploadResultRequest>* reader,
                                      v1::UploadResultResponse* response) {
  if (auto st = auth_.Check(*context, Role::kWorker, "UploadResult"); !st.ok()) return st;
  return Guard("UploadResult", [&] {
    v1::UploadResultRequest first;
    if (!reader->Read(&first) || first.part_case() != v1::UploadResultRequest::kHeader) {
      return Invalid("UploadResult: the first message must be the header");
    }
    const auto& h = first.header();
    std::int64_t id = 0;
    if (Status st = ParseId(h.run_id(), IdKind::kRun, "header.run_id", &id); !st.ok()) return st;
    if (h.total_bytes() > options_.max_result_bytes) {
      return Status(StatusCode::RESOURCE_EXHAUSTED,
                    "header.total_bytes = " + std::to_string(h.total_bytes()) +
                        ": larger than the server's --max-result-bytes " +
                        std::to_string(options_.max_result_bytes));
    }
    if (!IsSha256Hex(h.sha256())) {
      return Invalid("header.sha256 = '" + h.sha256().substr(0, 80) +
                     "': must be 64 lower-case hex digits");
    }
    std::vector<store::MetricValue> metrics;
    bool has_wall_time = false;
    for (int i = 0; i < h.metrics_size(); ++i) {
      const auto& m = h.metrics(i);
      const std::string at = "metrics[" + std::to_string(i) + "]";
      if (!m.run_id().empty() && m.run_id() != h.run_id()) {
        return Invalid(at + ".run_id = " + m.run_id() + ": differs from header.run_id " +
                       h.run_id());
      }
      if (m.metric().empty()) return Invalid(at + ".metric is empty: name the metric");
      if (Status st = ValidateMetricName("probe", m.probe(), i); !st.ok()) return st;
      if (Status st = ValidateMetricName("metric", m.metric(), i); !st.ok()) return st;
      if (!std::isfinite(m.value())) {
        return Invalid(at + " (" + m.probe() + "/" + m.metric() +
                       ") = " + std::to_string(m.value()) + ": must be finite");
      }
      has_wall_time = has_wall_time || (m.probe().empty() && m.metric() == "wall_time_s");
      metrics.push_back({m.probe(), m.metric(), m.value()});
    }
    if (!has_wall_time && h.wall_time_s() > 0 && std::isfinite(h.wall_time_s())) {
      metrics.push_back({"", "wall_time_s", h.wall_time_s()});
    }
    // Fail fast: a lost lease or a duplicate is known before any byte is stored.
    if (db_.CheckUpload(id, h.lease_token(), h.sha256())) {
      response->set_duplicate(true);
      *response->mutable_run() = RunMessage(db_.GetRun(id));
      return Status::OK;
    }
    const std::string dir = RunDir(id);
    fs::create_directories(dir);
    // One staging name per lease, so two attempts never write the same file.
    StagingFile part(dir + "/result.h5." + h.lease_token().substr(0, 16) + ".part");
    if (Status st = ReceiveData(context, reader, part, h.total_bytes(), h.sha256(), "UploadResult");
        !st.ok()) {
      return st;
    }
    const auto run = db_.GetRun(id);
    const store::AverageBounds bounds =
        AverageBoundsOf(db_.GetEnsemble(run.ensemble_id), run.sweep_point);
    {
      std::lock_guard<std::mutex> lock(H5Mutex());
      if (H5Fis_hdf5(part.path().c_str()) <= 0) {
        return Invalid("UploadResult: the file of " + h.run_id() + " is not an HDF5 file");
      }
      // The datasets the ensemble average reads may not declare more values than the case's grid.
      try {
        store::CheckResultBounds(part.path(), id, bounds);
      } catch (const store::H5Error& e) {
        return Invalid(std::string("UploadResult: ") + e.what());
      }
    }
    store::StagedFile staged{part.path(), dir + "/result.h5", h.total_bytes(), h.sha256()};
    const auto out = db_.CompleteUpload(id, h.lease_token(), staged, metrics);
    part.Keep();  // renamed into place by the transaction (or a duplicate: removed below)
    if (out.duplicate) fs::remove(part.path());
    response->set_duplicate(out.duplicate);
    *response->mutable_run() = RunMessage(out.run);
    if (!out.duplicate) {
      spdlog::info("{} SUCCEEDED ({} bytes, {} metrics)", RunName(id), h.total_bytes(),
                   metrics.size());
      UpdateAverage(out.run.ensemble_id, out.run.sweep_point);
    }
    return Status::OK;
  });
}

Status RiserServiceImpl::FailRun(grpc::ServerContext* context, const v1::FailRunRequest* request,
                                 v1::Run* response) {
  if (auto st = auth_.Check(*context, Role::kWorker, "FailRun"); !st.ok()) return st;
  return Guard("FailRun", [&] {
    std::int64_t id = 0;
    if (Status st = ParseId(request->run_id(), IdKind::kRun, "run_id", &id); !st.ok()) return st;
    std::string reason = request->reason().substr(0, 4000);
    const auto r = db_.FailRun(id, request->lease_token(), reason, request->retryable());
    spdlog::warn("{} attempt failed ({}): {} -> {}", RunName(id),
                 request->retryable() ? "retryable" : "not retryable", reason,
                 store::RunStateName(r.state));
    *response = RunMessage(r);
    return Status::OK;
  });
}

Status RiserServiceImpl::ReleaseRun(grpc::ServerContext* context,
                                    grpc::ServerReader<v1::ReleaseRunRequest>* reader,
                                    v1::Run* response) {
  if (auto st = auth_.Check(*context, Role::kWorker, "ReleaseRun"); !st.ok()) return st;
  return Guard("ReleaseRun", [&] {
    v1::ReleaseRunRequest first;
    if (!reader->Read(&first) || first.part_case() != v1::ReleaseRunRequest::kHeader) {
      return Invalid("ReleaseRun: the first message must be the header");
    }
    const auto& h = first.header();
    std::int64_t id = 0;
    if (Status st = ParseId(h.run_id(), IdKind::kRun, "header.run_id", &id); !st.ok()) return st;
    std::optional<store::StagedFile> staged;
    std::unique_ptr<StagingFile> part;
    if (h.checkpoint_bytes() > 0) {
      if (h.checkpoint_bytes() > options_.max_result_bytes) {
        return Status(StatusCode::RESOURCE_EXHAUSTED,
                      "header.checkpoint_bytes = " + std::to_string(h.checkpoint_bytes()) +
                          ": larger than the server's --max-result-bytes " +
                          std::to_string(options_.max_result_bytes));
      }
      if (!IsSha256Hex(h.checkpoint_sha256())) {
        return Invalid("header.checkpoint_sha256 = '" + h.checkpoint_sha256().substr(0, 80) +
                       "': must be 64 lower-case hex digits");
      }
      db_.CheckLease(id, h.lease_token());  // fail fast on a lost lease
      const std::string dir = RunDir(id);
      fs::create_directories(dir);
      part = std::make_unique<StagingFile>(dir + "/checkpoint." + h.lease_token().substr(0, 16) +
                                           ".part");
      if (Status st = ReceiveData(context, reader, *part, h.checkpoint_bytes(),
                                  h.checkpoint_sha256(), "ReleaseRun");
          !st.ok()) {
        return st;
      }
      staged = store::StagedFile{part->path(), dir + "/checkpoint.bin", h.checkpoint_bytes(),
                                 h.checkpoint_sha256()};
    }
    const auto r = db_.ReleaseRun(id, h.lease_token(), staged, FromProto(h.progress()));
    if (part) part->Keep();
    spdlog::info("{} released{}", RunName(id), staged ? " with a checkpoint" : "");
    *response = RunMessage(r);
    return Status::OK;
  });
}

Status RiserServiceImpl::DownloadCheckpoint(grpc::ServerContext* context,
                                            const v1::DownloadCheckpointRequest* request,
                                            grpc::ServerWriter<v1::FileChunk>* writer) {
  if (auto st = auth_.Check(*context, Role::kWorker, "DownloadCheckpoint"); !st.ok()) return st;
  return Guard("DownloadCheckpoint", [&] {
    std::int64_t id = 0;
    if (Status st = ParseId(request->run_id(), IdKind::kRun, "run_id", &id); !st.ok()) return st;
    const auto f = db_.Checkpoint(id, request->lease_token());
    return StreamFile(context, f.final_path, f.sha256, writer);
  });
}

// ---------------------------------------------------------------- ensemble averages

store::AverageBounds RiserServiceImpl::AverageBoundsOf(const store::EnsembleRecord& e,
                                                       std::uint32_t sweep_point) {
  v1::Case c;
  if (Status st = PointCase(e.case_text, SweepPointValues(e.sweep, sweep_point), &c); !st.ok()) {
    throw std::runtime_error(EnsembleName(e.id) + " sweep point " + std::to_string(sweep_point) +
                             ": the case does not resolve: " + st.error_message());
  }
  store::AverageBounds b;
  b.nx = static_cast<std::size_t>(std::max(0, c.grid().nx()));
  b.ny = static_cast<std::size_t>(std::max(0, c.grid().ny()));
  return b;
}

void RiserServiceImpl::UpdateAverage(std::int64_t ensemble_id, std::uint32_t sweep_point) {
  // Serialised, and the runs are read under the lock: the last writer always averages every run
  // committed before it started, so an older average never overwrites a newer one.
  std::lock_guard<std::mutex> lock(average_mu_);
  try {
    const auto runs = db_.SweepPointRuns(ensemble_id, sweep_point);
    if (runs.succeeded.empty()) return;
    const auto e = db_.GetEnsemble(ensemble_id);
    const store::AverageBounds bounds = AverageBoundsOf(e, sweep_point);
    std::lock_guard<std::mutex> h5(H5Mutex());
    store::UpdateEnsembleAverage(
        store::EnsembleAveragePath(options_.data_dir, ensemble_id, sweep_point), runs, bounds,
        e.case_sha256, ensemble_id, sweep_point);
  } catch (const std::exception& ex) {
    spdlog::error("ensemble average of {} sweep point {}: {}", EnsembleName(ensemble_id),
                  sweep_point, ex.what());
  }
}

void RiserServiceImpl::RegenerateAverages() {
  for (const auto& [ens, point] : db_.SweepPointsWithResults()) {
    if (stopping_) return;
    const std::string path = store::EnsembleAveragePath(options_.data_dir, ens, point);
    bool current = false;
    if (fs::exists(path)) {
      try {
        std::lock_guard<std::mutex> h5(H5Mutex());
        store::H5Reader r(path);
        current = r.ReadIntAttribute("/", "n") ==
                  static_cast<std::int64_t>(db_.SweepPointRuns(ens, point).succeeded.size());
      } catch (const std::exception&) {
        current = false;
      }
    }
    if (!current) {
      spdlog::info("rewriting the average of {} sweep point {}", EnsembleName(ens), point);
      UpdateAverage(ens, point);
    }
  }
}

// ---------------------------------------------------------------- the server

namespace {

std::string ReadWholeFile(const std::string& path, const char* flag) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ServerConfigError(std::string(flag) + " " + path + ": cannot read the file");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace

RiserServer::RiserServer(const ServerOptions& options) {
  if (options.data_dir.empty()) throw ServerConfigError("--data: give the data directory");
  const bool tokens = !options.client_tokens.empty() || !options.worker_tokens.empty();
  if (tokens && (options.client_tokens.empty() || options.worker_tokens.empty())) {
    throw ServerConfigError(
        std::string(options.client_tokens.empty() ? "--client-token-file" : "--worker-token-file") +
        " is missing: give both token files (one per role)");
  }
  if (!tokens && !options.insecure_no_auth) {
    throw ServerConfigError(
        "no token files: give --client-token-file and --worker-token-file, or "
        "--insecure-no-auth (accepted only on a loopback --listen address)");
  }
  if (!tokens && !IsLoopbackAddress(options.listen)) {
    throw ServerConfigError("--insecure-no-auth with --listen " + options.listen +
                            ": refused, an unauthenticated server may listen only on loopback "
                            "(127.0.0.1, ::1, localhost)");
  }
  if (options.lease_seconds < 1) {
    throw ServerConfigError("--lease-seconds = " + std::to_string(options.lease_seconds) +
                            ": must be >= 1");
  }
  if (options.tls_cert_file.empty() != options.tls_key_file.empty()) {
    throw ServerConfigError("--tls-cert and --tls-key go together: give both or neither");
  }
  const std::string plaintext = PlaintextWarning(options);
  if (!plaintext.empty() && !options.insecure_plaintext) {
    throw ServerConfigError("--listen " + options.listen +
                            ": refused: without TLS (--tls-cert, --tls-key) the server listens "
                            "only on a loopback address (127.0.0.0/8, ::1, localhost, unix "
                            "socket); give --tls-cert and --tls-key, or --insecure-plaintext to "
                            "serve plaintext on a trusted network");
  }
  if (!plaintext.empty()) spdlog::warn("riser-server: {}", plaintext);
  std::shared_ptr<grpc::ServerCredentials> creds = grpc::InsecureServerCredentials();
  if (!options.tls_cert_file.empty()) {
    grpc::SslServerCredentialsOptions ssl;
    ssl.pem_key_cert_pairs.push_back({ReadWholeFile(options.tls_key_file, "--tls-key"),
                                      ReadWholeFile(options.tls_cert_file, "--tls-cert")});
    creds = grpc::SslServerCredentials(ssl);
  }

  fs::create_directories(options.data_dir);
  db_ = std::make_unique<store::QueueDb>(options.data_dir + "/riser.db", options.clock);
  service_ = std::make_unique<RiserServiceImpl>(*db_, options);

  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  builder.AddListeningPort(options.listen, creds, &port_);
  builder.SetMaxReceiveMessageSize(options.max_message_bytes);
  builder.SetMaxSendMessageSize(options.max_message_bytes);
  builder.RegisterService(service_.get());
  server_ = builder.BuildAndStart();
  if (!server_ || port_ == 0) {
    throw std::runtime_error("--listen " + options.listen + ": cannot listen there");
  }
  const int interval = std::max(10, options.reaper_interval_ms);
  reaper_ = std::thread([this, interval] {
    std::unique_lock<std::mutex> lock(stop_mu_);
    while (!stop_cv_.wait_for(lock, std::chrono::milliseconds(interval), [&] { return stop_; })) {
      lock.unlock();
      try {
        if (const int n = db_->ReapExpired()) {
          spdlog::warn("{} lease(s) expired: runs requeued or failed", n);
        }
      } catch (const std::exception& e) {
        spdlog::error("lease reaper: {}", e.what());
      }
      lock.lock();
    }
  });
  regenerate_ = std::thread([this] {
    try {
      service_->RegenerateAverages();
    } catch (const std::exception& e) {
      spdlog::error("regenerating ensemble averages: {}", e.what());
    }
  });
}

void RiserServer::Shutdown() {
  std::call_once(shutdown_once_, [&] {
    if (auto* health = server_->GetHealthCheckService()) health->Shutdown();
    service_->Stop();
    server_->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(2));
    {
      std::lock_guard<std::mutex> lock(stop_mu_);
      stop_ = true;
    }
    stop_cv_.notify_all();
    if (reaper_.joinable()) reaper_.join();
    if (regenerate_.joinable()) regenerate_.join();
  });
}

RiserServer::~RiserServer() { Shutdown(); }

}  // namespace riser::server
