#include "client/service_commands.h"

#include <google/protobuf/util/json_util.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <random>
#include <set>
#include <sstream>
#include <thread>
#include <utility>

#include "casespec/case_file.h"
#include "client/commands.h"
#include "rpc/channel.h"
#include "rpc/file_transfer.h"
#include "rpc/token_file.h"

namespace riser::client {
namespace {

namespace v1 = riser::v1;
using std::chrono::milliseconds;

constexpr const char* kDefaultServer = "127.0.0.1:50051";

// ------------------------------------------------------------------ formatting

std::string ToJson(const google::protobuf::Message& m) {
  google::protobuf::util::JsonPrintOptions o;
  o.always_print_primitive_fields = true;
  o.preserve_proto_field_names = true;
  std::string s;
  const auto status = google::protobuf::util::MessageToJsonString(m, &s, o);
  if (!status.ok()) return "{}";
  return s;
}

// A number for a table: 6 significant digits, or every digit needed to read it back for CSV.
std::string Num(double v, bool csv) {
  char buf[40];
  std::snprintf(buf, sizeof buf, csv ? "%.17g" : "%.6g", v);
  return buf;
}

std::string FormatTime(std::int64_t unix_ms) {
  if (unix_ms <= 0) return "-";
  const std::time_t t = static_cast<std::time_t>(unix_ms / 1000);
  std::tm tm{};
  localtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M:%S", &tm);
  return buf;
}

std::string FormatDuration(double s) {
  if (!std::isfinite(s) || s < 0) return "?";
  const long r = std::lround(s);
  char buf[32];
  std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", r / 3600, (r / 60) % 60, r % 60);
  return buf;
}

std::string StateName(v1::RunState s) { return v1::RunState_Name(s); }

bool Terminal(v1::RunState s) {
  return s == v1::SUCCEEDED || s == v1::FAILED || s == v1::CANCELLED;
}

double Fraction(const v1::Progress& p) {
  return p.end_time_s() > 0 ? std::clamp(p.sim_time_s() / p.end_time_s(), 0.0, 1.0) : 0.0;
}

std::string SweepText(const google::protobuf::RepeatedPtrField<v1::SweepValue>& sweep) {
  std::string s;
  for (const auto& v : sweep) s += (s.empty() ? "" : " ") + v.path() + "=" + v.value();
  return s.empty() ? "-" : s;
}

std::string CsvCell(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) {
    if (c == '"') q += '"';
    q += c;
  }
  return q + "\"";
}

// Rows of strings printed aligned (text) or as CSV.
class Table {
 public:
  explicit Table(std::vector<std::string> header) : header_(std::move(header)) {}
  void Add(std::vector<std::string> row) { rows_.push_back(std::move(row)); }
  bool empty() const { return rows_.empty(); }
  void Print(std::ostream& out, bool csv) const {
    if (csv) {
      auto line = [&](const std::vector<std::string>& r) {
        for (std::size_t k = 0; k < r.size(); ++k) out << (k ? "," : "") << CsvCell(r[k]);
        out << "\n";
      };
      line(header_);
      for (const auto& r : rows_) line(r);
      return;
    }
    std::vector<std::size_t> width(header_.size());
    for (std::size_t k = 0; k < header_.size(); ++k) width[k] = header_[k].size();
    for (const auto& r : rows_) {
      for (std::size_t k = 0; k < r.size() && k < width.size(); ++k) {
        width[k] = std::max(width[k], r[k].size());
      }
    }
    auto line = [&](const std::vector<std::string>& r) {
      std::string s;
      for (std::size_t k = 0; k < r.size(); ++k) {
        s += r[k];
        if (k + 1 < r.size()) s += std::string(width[k] - r[k].size() + 2, ' ');
      }
      out << s << "\n";
    };
    line(header_);
    for (const auto& r : rows_) line(r);
  }

 private:
  std::vector<std::string> header_;
  std::vector<std::vector<std::string>> rows_;
};

// ------------------------------------------------------------------ ids

enum class IdKind { kRun, kEnsemble, kBad };

IdKind KindOf(const std::string& id) {
  auto numbered = [&](const std::string& prefix) {
    if (id.rfind(prefix, 0) != 0 || id.size() == prefix.size()) return false;
    return std::all_of(id.begin() + static_cast<long>(prefix.size()), id.end(),
                       [](char c) { return c >= '0' && c <= '9'; });
  };
  if (numbered("run-")) return IdKind::kRun;
  if (numbered("ens-")) return IdKind::kEnsemble;
  return IdKind::kBad;
}

int BadId(const std::string& id, std::ostream& err, const char* allowed = "ens-<n> or run-<n>") {
  err << "riser: id '" << id << "': must be " << allowed << " (e.g. ens-1, run-3)\n";
  return kExitBadInput;
}

// ------------------------------------------------------------------ state

struct Common {
  std::string server;
  std::string token;
  std::string token_file;
  std::string tls_ca;
  double timeout_s = 30;
  bool json = false;
  bool csv = false;
};

// A connection resolved from the flags and the environment, or the exit code of why not.
struct Resolved {
  std::unique_ptr<rpc::Connection> conn;
  int exit_code = 0;
};

Resolved Connect(const Common& c, std::ostream& err) {
  Resolved r;
  rpc::ChannelConfig config;
  config.address = c.server;
  if (config.address.empty()) {
    const char* env = std::getenv("RISER_SERVER");
    config.address = env != nullptr && *env != '\0' ? env : kDefaultServer;
  }
  try {
    if (!c.token.empty()) {
      config.token = c.token;
    } else if (!c.token_file.empty()) {
      config.token = rpc::ReadFirstToken(c.token_file, "--token-file");
    } else if (const char* t = std::getenv("RISER_TOKEN"); t != nullptr && *t != '\0') {
      config.token = t;
    } else if (const char* f = std::getenv("RISER_TOKEN_FILE"); f != nullptr && *f != '\0') {
      config.token = rpc::ReadFirstToken(f, "RISER_TOKEN_FILE");
    } else {
      err << "riser: no client token: give --token-file FILE or --token TOKEN, or set RISER_TOKEN "
             "or RISER_TOKEN_FILE\n";
      r.exit_code = kExitBadInput;
      return r;
    }
    for (const char ch : config.token) {
      if (ch < 0x21 || ch > 0x7e) {
        err << "riser: the token contains a character outside printable ASCII\n";
        r.exit_code = kExitBadInput;
        return r;
      }
    }
    config.tls_ca_path = c.tls_ca;
    r.conn = std::make_unique<rpc::Connection>(config);
  } catch (const std::exception& e) {
    err << "riser: " << e.what() << "\n";
    r.exit_code = kExitBadInput;
  }
  return r;
}

milliseconds Timeout(const Common& c) {
  return milliseconds(static_cast<long>(std::max(0.0, c.timeout_s) * 1000));
}

int RpcFailed(const std::string& rpc, const grpc::Status& s, const rpc::Connection& conn,
              std::ostream& err) {
  err << rpc::FormatRpcError(rpc, s, conn.config().address) << "\n";
  return rpc::ExitCodeForStatus(s);
}

// ------------------------------------------------------------------ printing runs and ensembles

void PrintRun(const v1::Run& r, std::ostream& out) {
  out << r.run_id() << "  " << StateName(r.state())
      << (r.cancel_requested() ? " (cancel asked)" : "") << "  ensemble " << r.ensemble_id()
      << "  index " << r.index() << " (sweep point " << r.sweep_point() << ", seed index "
      << r.seed_index() << ")  seed " << r.seed() << "\n";
  if (!r.sweep().empty()) out << "sweep: " << SweepText(r.sweep()) << "\n";
  out << "created " << FormatTime(r.created_unix_ms());
  if (r.finished_unix_ms() > 0) out << ", finished " << FormatTime(r.finished_unix_ms());
  out << "\n";
  if (r.has_progress() && (r.progress().step() > 0 || r.progress().end_time_s() > 0)) {
    const auto& p = r.progress();
    out << "progress: " << Num(100 * Fraction(p), false) << "%  t = " << Num(p.sim_time_s(), false)
        << " / " << Num(p.end_time_s(), false) << " s, step " << p.step() << ", "
        << Num(p.steps_per_s(), false) << " steps/s";
    if (!Terminal(r.state())) out << ", eta " << FormatDuration(p.eta_s());
    out << "\n";
  }
  if (!r.worker_id().empty() && !Terminal(r.state())) {
    out << "worker: " << r.worker_id() << ", lease until " << FormatTime(r.lease_expires_unix_ms())
        << "\n";
  }
  out << "attempts: " << r.attempts_used() << " of " << r.max_attempts() << "\n";
  for (const auto& a : r.attempts()) {
    out << "  #" << a.number() << " " << (a.worker_id().empty() ? "-" : a.worker_id()) << "  "
        << FormatTime(a.started_unix_ms()) << " .. " << FormatTime(a.ended_unix_ms()) << "  "
        << (a.outcome().empty() ? "running" : a.outcome()) << "\n";
  }
  if (r.state() == v1::SUCCEEDED) {
    out << "result: " << r.result_bytes() << " bytes, sha256 " << r.result_sha256() << "\n";
  }
  if (!r.error().empty()) out << "error: " << r.error() << "\n";
}

std::string Counts(const v1::Ensemble& e) {
  std::ostringstream o;
  o << "queued " << e.queued() << ", running " << e.running() << ", succeeded " << e.succeeded()
    << ", failed " << e.failed() << ", cancelled " << e.cancelled() << " of " << e.total();
  return o.str();
}

void PrintEnsemble(const v1::Ensemble& e, std::ostream& out) {
  out << e.ensemble_id() << (e.label().empty() ? "" : "  '" + e.label() + "'") << "  case '"
      << e.case_name() << "' (sha256 " << e.case_sha256().substr(0, 12) << ")  created "
      << FormatTime(e.created_unix_ms()) << "\n";
  for (const auto& axis : e.sweep()) {
    out << "sweep: " << axis.path() << " =";
    for (const auto& v : axis.values()) out << " " << v;
    out << "\n";
  }
  out << e.seed_count() << " seed(s) x " << e.sweep_points() << " sweep point(s) = " << e.total()
      << " run(s): " << Counts(e) << (e.done() ? "  [done]" : "") << "\n";
  if (e.has_average())
    out << "ensemble average: download with `riser download " << e.ensemble_id() << " -o FILE`\n";
}

// Every page of ListRuns.
grpc::Status ListAllRuns(const rpc::Connection& conn, const Common& c, v1::ListRunsRequest req,
                         v1::ListRunsResponse* all) {
  req.set_page_size(1000);
  while (true) {
    v1::ListRunsResponse page;
    auto ctx = conn.Context(Timeout(c));
    const grpc::Status s = conn.stub().ListRuns(ctx.get(), req, &page);
    if (!s.ok()) return s;
    for (auto& r : *page.mutable_runs()) *all->add_runs() = std::move(r);
    if (page.next_page_token().empty()) return grpc::Status::OK;
    req.set_page_token(page.next_page_token());
  }
}

grpc::Status QueryAllMetrics(const rpc::Connection& conn, const Common& c,
                             v1::QueryMetricsRequest req, v1::QueryMetricsResponse* all) {
  req.set_page_size(10000);
  while (true) {
    v1::QueryMetricsResponse page;
    auto ctx = conn.Context(Timeout(c));
    const grpc::Status s = conn.stub().QueryMetrics(ctx.get(), req, &page);
    if (!s.ok()) return s;
    for (auto& row : *page.mutable_rows()) *all->add_rows() = std::move(row);
    if (page.next_page_token().empty()) return grpc::Status::OK;
    req.set_page_token(page.next_page_token());
  }
}

// ------------------------------------------------------------------ the commands

struct SubmitArgs {
  std::string case_path;
  std::vector<std::string> overrides;
  std::uint32_t seeds = 0;
  std::vector<std::uint64_t> seed_list;
  std::vector<std::string> sweep;
  std::string label;
  std::uint32_t max_attempts = 0;
  std::string idempotency_key;
};

std::string RandomIdempotencyKey() {
  std::random_device device;
  std::string key = "riser-cli-";
  char hex[9];
  for (int i = 0; i < 4; ++i) {
    std::snprintf(hex, sizeof hex, "%08x", static_cast<unsigned>(device()));
    key += hex;
  }
  return key;
}

int Submit(const Common& c, const SubmitArgs& a, std::ostream& out, std::ostream& err) {
  // Parse locally first: malformed text and bad overrides are reported against the user's file.
  const auto read = casespec::ReadCaseWithOverrides(a.case_path, a.overrides);
  if (!read.ok()) {
    for (const auto& e : read.errors) err << e.ToString() << "\n";
    err << a.case_path << ": " << read.errors.size() << " error(s) reading the case\n";
    return kExitBadInput;
  }
  v1::SubmitEnsembleRequest req;
  {
    std::ifstream in(a.case_path, std::ios::binary);
    std::ostringstream text;
    text << in.rdbuf();
    req.set_case_textproto(text.str());
  }
  for (const auto& o : a.overrides) req.add_overrides(o);
  if (!a.seed_list.empty()) {
    for (auto s : a.seed_list) req.mutable_seed_list()->add_seeds(s);
  } else {
    req.set_seed_count(a.seeds > 0 ? a.seeds : 1);
  }
  for (const auto& spec : a.sweep) {
    const auto eq = spec.find('=');
    auto bad = [&](const std::string& why) {
      err << "riser: --sweep '" << spec << "': " << why
          << " (expected path=v1,v2,..., e.g. --sweep gas.superficial_velocity_m_s=4.5,4.9)\n";
      return kExitBadInput;
    };
    if (eq == std::string::npos || eq == 0) return bad("no field path before '='");
    auto* axis = req.add_sweep();
    axis->set_path(spec.substr(0, eq));
    std::stringstream values(spec.substr(eq + 1));
    std::string v;
    while (std::getline(values, v, ',')) {
      if (v.empty()) return bad("empty value");
      axis->add_values(v);
    }
    if (axis->values().empty()) return bad("no values after '='");
  }
  req.set_max_attempts(a.max_attempts);
  req.set_label(a.label);
  // Without --idempotency-key the CLI makes one (128 random bits), so that the channel's retry of
  // an UNAVAILABLE submission (rpc/channel.h) can never queue the ensemble twice.
  req.set_idempotency_key(a.idempotency_key.empty() ? RandomIdempotencyKey() : a.idempotency_key);

  auto r = Connect(c, err);
  if (!r.conn) return r.exit_code;
  v1::SubmitEnsembleResponse resp;
  auto ctx = r.conn->Context(Timeout(c));
  const grpc::Status s = r.conn->stub().SubmitEnsemble(ctx.get(), req, &resp);
  if (!s.ok()) {
    if (s.error_code() == grpc::StatusCode::INVALID_ARGUMENT) {
      err << a.case_path << ": the server refused the case:\n";
    }
    return RpcFailed("SubmitEnsemble", s, *r.conn, err);
  }
  if (c.json) {
    out << ToJson(resp) << "\n";
    return kExitOk;
  }
  out << resp.ensemble_id() << ": " << (resp.existing() ? "already submitted, " : "queued ")
      << resp.run_ids_size() << " run(s) of case '" << read.value.name() << "' (sha256 "
      << resp.case_sha256().substr(0, 12) << "):";
  for (const auto& id : resp.run_ids()) out << " " << id;
  out << "\nwatch with: riser watch " << resp.ensemble_id() << "\n";
  return kExitOk;
}

int StatusSummary(const Common& c, const rpc::Connection& conn, std::ostream& out,
                  std::ostream& err) {
  v1::ListRunsResponse all;
  const grpc::Status s = ListAllRuns(conn, c, v1::ListRunsRequest(), &all);
  if (!s.ok()) return RpcFailed("ListRuns", s, conn, err);
  // The most recent ensembles (ids grow with submission), newest first.
  std::vector<std::string> ensembles;
  std::set<std::string> seen;
  for (int k = all.runs_size() - 1; k >= 0 && ensembles.size() < 10; --k) {
    const auto& id = all.runs(k).ensemble_id();
    if (seen.insert(id).second) ensembles.push_back(id);
  }
  auto number = [](const std::string& id) { return std::atoll(id.c_str() + 4); };
  std::sort(ensembles.begin(), ensembles.end(),
            [&](const std::string& x, const std::string& y) { return number(x) > number(y); });
  std::vector<v1::Ensemble> infos;
  for (const auto& id : ensembles) {
    v1::GetEnsembleRequest req;
    req.set_ensemble_id(id);
    v1::Ensemble e;
    auto ctx = conn.Context(Timeout(c));
    const grpc::Status es = conn.stub().GetEnsemble(ctx.get(), req, &e);
    if (!es.ok()) return RpcFailed("GetEnsemble", es, conn, err);
    infos.push_back(std::move(e));
  }
  std::vector<const v1::Run*> active;
  std::map<v1::RunState, int> by_state;
  for (const auto& r : all.runs()) {
    ++by_state[r.state()];
    if (r.state() == v1::LEASED || r.state() == v1::RUNNING) active.push_back(&r);
  }
  if (c.json) {
    out << "{\"ensembles\": [";
    for (std::size_t k = 0; k < infos.size(); ++k) out << (k ? ", " : "") << ToJson(infos[k]);
    out << "], \"active_runs\": [";
    for (std::size_t k = 0; k < active.size(); ++k) out << (k ? ", " : "") << ToJson(*active[k]);
    out << "], \"runs_by_state\": {";
    bool first = true;
    for (const auto& [state, n] : by_state) {
      out << (first ? "" : ", ") << "\"" << StateName(state) << "\": " << n;
      first = false;
    }
    out << "}}\n";
    return kExitOk;
  }
  if (all.runs().empty()) {
    out << "no runs yet (submit one with `riser submit CASE`)\n";
    return kExitOk;
  }
  out << all.runs_size() << " run(s):";
  for (const auto& [state, n] : by_state) out << " " << StateName(state) << " " << n;
  out << "\n\n";
  Table t({"ensemble", "label", "case", "created", "runs", "queued", "running", "succeeded",
           "failed", "cancelled", "done"});
  for (const auto& e : infos) {
    t.Add({e.ensemble_id(), e.label(), e.case_name(), FormatTime(e.created_unix_ms()),
           std::to_string(e.total()), std::to_string(e.queued()), std::to_string(e.running()),
           std::to_string(e.succeeded()), std::to_string(e.failed()), std::to_string(e.cancelled()),
           e.done() ? "yes" : "no"});
  }
  t.Print(out, c.csv);
  if (!active.empty() && !c.csv) {
    out << "\n";
    Table a({"run", "ensemble", "state", "worker", "progress", "eta"});
    for (const auto* r : active) {
      a.Add({r->run_id(), r->ensemble_id(), StateName(r->state()), r->worker_id(),
             Num(100 * Fraction(r->progress()), false) + "%",
             FormatDuration(r->progress().eta_s())});
    }
    a.Print(out, false);
  }
  return kExitOk;
}

int Status(const Common& c, const std::string& id, std::ostream& out, std::ostream& err) {
  const IdKind kind = id.empty() ? IdKind::kBad : KindOf(id);
  if (!id.empty() && kind == IdKind::kBad) return BadId(id, err);
  auto r = Connect(c, err);
  if (!r.conn) return r.exit_code;
  if (id.empty()) return StatusSummary(c, *r.conn, out, err);
  auto ctx = r.conn->Context(Timeout(c));
  if (kind == IdKind::kRun) {
    v1::GetRunRequest req;
    req.set_run_id(id);
    v1::Run run;
    const grpc::Status s = r.conn->stub().GetRun(ctx.get(), req, &run);
    if (!s.ok()) return RpcFailed("GetRun", s, *r.conn, err);
    if (c.json) {
      out << ToJson(run) << "\n";
    } else {
      PrintRun(run, out);
    }
    return kExitOk;
  }
  v1::GetEnsembleRequest req;
  req.set_ensemble_id(id);
  v1::Ensemble e;
  const grpc::Status s = r.conn->stub().GetEnsemble(ctx.get(), req, &e);
  if (!s.ok()) return RpcFailed("GetEnsemble", s, *r.conn, err);
  if (c.json) {
    out << ToJson(e) << "\n";
  } else {
    PrintEnsemble(e, out);
  }
  return kExitOk;
}

struct WatchArgs {
  std::string id;
  std::uint32_t interval_ms = 500;
  double max_wait_s = 0;    // 0: no limit
  double reconnect_s = 60;  // how long to keep retrying a lost server
};

// Progress display: a redrawn line on a terminal, a line per change otherwise.
class Display {
 public:
  Display(std::ostream& out, bool json) : out_(out), json_(json), tty_(isatty(STDOUT_FILENO)) {}
  void Show(const std::string& line) {
    if (json_) return;
    if (tty_ && &out_ == &std::cout) {
      out_ << "\r" << line << "\033[K" << std::flush;
      pending_ = true;
    } else if (line != last_) {
      out_ << line << "\n" << std::flush;
    }
    last_ = line;
  }
  void End() {
    if (pending_) out_ << "\n" << std::flush;
    pending_ = false;
  }

 private:
  std::ostream& out_;
  bool json_;
  bool tty_;
  bool pending_ = false;
  std::string last_;
};

std::string Bar(double frac, int width) {
  const int filled = static_cast<int>(std::lround(std::clamp(frac, 0.0, 1.0) * width));
  return "[" + std::string(filled, '#') + std::string(width - filled, '.') + "]";
}

std::string RunLine(const v1::Run& r) {
  const auto& p = r.progress();
  std::string line = r.run_id() + " " + StateName(r.state());
  if (r.state() == v1::RUNNING || r.state() == v1::LEASED || r.state() == v1::SUCCEEDED) {
    const double frac = r.state() == v1::SUCCEEDED ? 1.0 : Fraction(p);
    line += " " + Bar(frac, 30) + " " + Num(100 * frac, false) + "%";
    if (p.end_time_s() > 0) {
      line += "  t = " + Num(p.sim_time_s(), false) + " / " + Num(p.end_time_s(), false) + " s";
    }
    if (r.state() != v1::SUCCEEDED && p.steps_per_s() > 0) {
      line += "  " + Num(p.steps_per_s(), false) + " steps/s  eta " + FormatDuration(p.eta_s());
    }
  }
  if (r.attempts_used() > 1) line += "  (attempt " + std::to_string(r.attempts_used()) + ")";
  return line;
}

int Watch(const Common& c, const WatchArgs& a, std::ostream& out, std::ostream& err) {
  const IdKind kind = KindOf(a.id);
  if (kind == IdKind::kBad) return BadId(a.id, err);
  auto r = Connect(c, err);
  if (!r.conn) return r.exit_code;
  const auto& conn = *r.conn;
  const auto start = std::chrono::steady_clock::now();
  auto elapsed = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };
  Display display(out, c.json);
  bool connected = false;  // reached the server at least once
  std::chrono::steady_clock::time_point lost_since;
  bool lost = false;
  // A transient failure: keep trying for reconnect_s once the server has answered once.
  auto transient = [&](const std::string& rpc, const grpc::Status& s) -> std::optional<int> {
    if (!connected || !rpc::IsTransient(s)) {
      display.End();
      return RpcFailed(rpc, s, conn, err);
    }
    if (!lost) {
      lost = true;
      lost_since = std::chrono::steady_clock::now();
      display.End();
      err << rpc::FormatRpcError(rpc, s, conn.config().address) << "; reconnecting\n";
    }
    if (std::chrono::duration<double>(std::chrono::steady_clock::now() - lost_since).count() >
        a.reconnect_s) {
      err << "riser: watch: gave up after " << a.reconnect_s << " s without the server\n";
      return kExitFailed;
    }
    std::this_thread::sleep_for(milliseconds(500));
    return std::nullopt;
  };
  auto timed_out = [&]() {
    if (a.max_wait_s > 0 && elapsed() > a.max_wait_s) {
      display.End();
      err << "riser: watch " << a.id << ": still not finished after " << a.max_wait_s << " s\n";
      return true;
    }
    return false;
  };

  if (kind == IdKind::kRun) {
    while (true) {
      v1::WatchRunRequest req;
      req.set_run_id(a.id);
      req.set_min_interval_ms(a.interval_ms);
      auto ctx = conn.Context();
      if (a.max_wait_s > 0) {
        ctx->set_deadline(std::chrono::system_clock::now() +
                          milliseconds(static_cast<long>(1000 * (a.max_wait_s - elapsed())) + 1));
      }
      auto reader = conn.stub().WatchRun(ctx.get(), req);
      v1::Run run;
      bool terminal = false;
      while (reader->Read(&run)) {
        connected = true;
        lost = false;
        if (c.json) {
          out << ToJson(run) << "\n" << std::flush;
        } else {
          display.Show(RunLine(run));
        }
        if (Terminal(run.state())) terminal = true;
      }
      const grpc::Status s = reader->Finish();
      if (terminal) {
        display.End();
        if (run.state() == v1::SUCCEEDED) {
          if (!c.json) out << run.run_id() << " succeeded\n";
          return kExitOk;
        }
        err << "riser: " << run.run_id() << " " << StateName(run.state())
            << (run.error().empty() ? "" : ": " + run.error()) << "\n";
        return kExitFailed;
      }
      if (timed_out()) return kExitFailed;
      if (s.ok()) continue;  // the stream ended without a terminal state: watch again
      if (auto rc = transient("WatchRun", s)) return *rc;
    }
  }

  while (true) {
    v1::GetEnsembleRequest req;
    req.set_ensemble_id(a.id);
    v1::Ensemble e;
    auto ctx = conn.Context(Timeout(c));
    const grpc::Status s = conn.stub().GetEnsemble(ctx.get(), req, &e);
    if (!s.ok()) {
      if (auto rc = transient("GetEnsemble", s)) return *rc;
      continue;
    }
    connected = true;
    lost = false;
    if (c.json) {
      out << ToJson(e) << "\n" << std::flush;
    } else {
      const double frac =
          e.total() > 0 ? double(e.succeeded() + e.failed() + e.cancelled()) / e.total() : 0.0;
      display.Show(e.ensemble_id() + " " + Bar(frac, 30) + " " + Counts(e));
    }
    if (e.done()) {
      display.End();
      if (e.succeeded() == e.total()) {
        if (!c.json) out << e.ensemble_id() << ": all " << e.total() << " run(s) succeeded\n";
        return kExitOk;
      }
      err << "riser: " << e.ensemble_id() << " finished with " << e.failed() << " failed and "
          << e.cancelled() << " cancelled of " << e.total() << " run(s)\n";
      return kExitFailed;
    }
    if (timed_out()) return kExitFailed;
    std::this_thread::sleep_for(milliseconds(a.interval_ms));
  }
}

struct RunsArgs {
  std::string ensemble;
  std::vector<std::string> states;
};

int Runs(const Common& c, const RunsArgs& a, std::ostream& out, std::ostream& err) {
  v1::ListRunsRequest req;
  if (!a.ensemble.empty()) {
    if (KindOf(a.ensemble) != IdKind::kEnsemble) return BadId(a.ensemble, err, "ens-<n>");
    req.set_ensemble_id(a.ensemble);
  }
  for (const auto& name : a.states) {
    std::string upper = name;
    std::transform(upper.begin(), upper.end(), upper.begin(),
                   [](unsigned char ch) { return static_cast<char>(std::toupper(ch)); });
    v1::RunState st;
    if (!v1::RunState_Parse(upper, &st) || st == v1::RUN_STATE_UNSPECIFIED) {
      err << "riser: --state " << name
          << ": not a run state (QUEUED, LEASED, RUNNING, SUCCEEDED, FAILED, CANCELLED)\n";
      return kExitBadInput;
    }
    req.add_states(st);
  }
  auto r = Connect(c, err);
  if (!r.conn) return r.exit_code;
  v1::ListRunsResponse all;
  const grpc::Status s = ListAllRuns(*r.conn, c, req, &all);
  if (!s.ok()) return RpcFailed("ListRuns", s, *r.conn, err);
  if (c.json) {
    out << ToJson(all) << "\n";
    return kExitOk;
  }
  Table t({"run", "ensemble", "index", "sweep", "seed", "state", "attempts", "progress", "worker",
           "created"});
  for (const auto& run : all.runs()) {
    t.Add({run.run_id(), run.ensemble_id(), std::to_string(run.index()), SweepText(run.sweep()),
           std::to_string(run.seed()), StateName(run.state()),
           std::to_string(run.attempts_used()) + "/" + std::to_string(run.max_attempts()),
           Num(100 * Fraction(run.progress()), c.csv) + (c.csv ? "" : "%"), run.worker_id(),
           FormatTime(run.created_unix_ms())});
  }
  t.Print(out, c.csv);
  return kExitOk;
}

int Cancel(const Common& c, const std::string& id, std::ostream& out, std::ostream& err) {
  const IdKind kind = KindOf(id);
  if (kind == IdKind::kBad) return BadId(id, err);
  auto r = Connect(c, err);
  if (!r.conn) return r.exit_code;
  auto ctx = r.conn->Context(Timeout(c));
  if (kind == IdKind::kRun) {
    v1::CancelRunRequest req;
    req.set_run_id(id);
    v1::Run run;
    const grpc::Status s = r.conn->stub().CancelRun(ctx.get(), req, &run);
    if (!s.ok()) return RpcFailed("CancelRun", s, *r.conn, err);
    if (c.json) {
      out << ToJson(run) << "\n";
    } else {
      out << run.run_id() << ": " << StateName(run.state())
          << (run.state() == v1::CANCELLED ? "" : " (its worker is told to stop)") << "\n";
    }
    return kExitOk;
  }
  v1::CancelEnsembleRequest req;
  req.set_ensemble_id(id);
  v1::Ensemble e;
  const grpc::Status s = r.conn->stub().CancelEnsemble(ctx.get(), req, &e);
  if (!s.ok()) return RpcFailed("CancelEnsemble", s, *r.conn, err);
  if (c.json) {
    out << ToJson(e) << "\n";
  } else {
    out << e.ensemble_id() << ": cancelled; " << Counts(e) << "\n";
  }
  return kExitOk;
}

struct MetricsArgs {
  std::string id;
  std::string probe;
  std::string metric;
  std::optional<std::uint32_t> sweep_point;
};

// The per-probe metric a worker uploads for each run: 1 when the probe's cluster statistics are
// not distinguishable from its noise null model (counting noise), 0 when they are. Its ensemble
// mean is the fraction of the seeds flagged.
constexpr const char* kNoiseMetric = "noise_dominated";

// Whether a --metric filter leaves the noise_dominated rows out of the answer.
bool FilterDropsNoise(const std::string& metric) {
  return !metric.empty() && metric != kNoiseMetric;
}

// A table cell: `text`, or for an empty one "-" in the text table and nothing in CSV.
std::string CellOrDash(const std::string& text, bool csv) {
  return text.empty() ? (csv ? "" : "-") : text;
}

int Metrics(const Common& c, const MetricsArgs& a, std::ostream& out, std::ostream& err) {
  const IdKind kind = KindOf(a.id);
  if (kind == IdKind::kBad) return BadId(a.id, err);
  v1::QueryMetricsRequest req;
  if (kind == IdKind::kRun) {
    req.set_run_id(a.id);
  } else {
    req.set_ensemble_id(a.id);
  }
  req.set_probe(a.probe);
  req.set_metric(a.metric);
  if (a.sweep_point) req.set_sweep_point(*a.sweep_point);
  auto r = Connect(c, err);
  if (!r.conn) return r.exit_code;
  v1::QueryMetricsResponse all;
  if (grpc::Status s = QueryAllMetrics(*r.conn, c, req, &all); !s.ok()) {
    return RpcFailed("QueryMetrics", s, *r.conn, err);
  }
  if (c.json) {
    out << ToJson(all) << "\n";
    return kExitOk;
  }
  if (all.rows().empty() && !c.csv) {
    out << a.id << ": no metrics (yet): metrics appear as runs succeed\n";
    return kExitOk;
  }
  // The noise verdict of each (run, probe): from the rows fetched, or, when --metric left them
  // out and some row has a probe, from a second query with the same filters.
  std::map<std::pair<std::string, std::string>, bool> noise_dominated;
  auto collect = [&](const v1::QueryMetricsResponse& rows) {
    for (const auto& row : rows.rows()) {
      if (row.metric() == kNoiseMetric && !row.probe().empty()) {
        noise_dominated[{row.run_id(), row.probe()}] = row.value() != 0;
      }
    }
  };
  const bool any_probe = std::any_of(all.rows().begin(), all.rows().end(),
                                     [](const v1::MetricRow& row) { return !row.probe().empty(); });
  if (FilterDropsNoise(a.metric) && any_probe) {
    v1::QueryMetricsRequest noise_req = req;
    noise_req.set_metric(kNoiseMetric);
    v1::QueryMetricsResponse noise_rows;
    if (grpc::Status s = QueryAllMetrics(*r.conn, c, noise_req, &noise_rows); !s.ok()) {
      return RpcFailed("QueryMetrics", s, *r.conn, err);
    }
    collect(noise_rows);
  } else {
    collect(all);
  }
  Table t({"run", "sweep_point", "seed", "probe", "noise", "metric", "value"});
  bool any_noise = false;
  for (const auto& row : all.rows()) {
    std::string noise;
    if (const auto it = noise_dominated.find({row.run_id(), row.probe()});
        it != noise_dominated.end()) {
      noise = it->second ? "yes" : "no";
      any_noise = true;
    }
    t.Add({row.run_id(), std::to_string(row.sweep_point()), std::to_string(row.seed()),
           CellOrDash(row.probe(), c.csv), CellOrDash(noise, c.csv), row.metric(),
           Num(row.value(), c.csv)});
  }
  t.Print(out, c.csv);
  if (any_noise && !c.csv) {
    out << "\nnoise: yes = the probe's cluster statistics are not distinguishable from its noise "
           "null model (docs/analysis.md)\n";
  }
  return kExitOk;
}

struct EnsembleArgs {
  std::string id;
  std::string probe;
  std::string metric;
};

int EnsembleStats(const Common& c, const EnsembleArgs& a, std::ostream& out, std::ostream& err) {
  if (KindOf(a.id) != IdKind::kEnsemble) return BadId(a.id, err, "ens-<n>");
  auto r = Connect(c, err);
  if (!r.conn) return r.exit_code;
  v1::GetEnsembleStatsRequest req;
  req.set_ensemble_id(a.id);
  req.set_probe(a.probe);
  req.set_metric(a.metric);
  v1::EnsembleStats stats;
  auto ctx = r.conn->Context(Timeout(c));
  const grpc::Status s = r.conn->stub().GetEnsembleStats(ctx.get(), req, &stats);
  if (!s.ok()) return RpcFailed("GetEnsembleStats", s, *r.conn, err);
  if (c.json) {
    out << ToJson(stats) << "\n";
    return kExitOk;
  }
  // "k/n" per (sweep point, probe): k of the n runs flagged noise_dominated (k = mean x n,
  // rounded), from the statistics fetched or, when --metric left them out and some row has a
  // probe, from a second call with the same probe filter.
  std::map<std::pair<std::uint32_t, std::string>, std::string> noise_counts;
  auto collect = [&](const v1::EnsembleStats& answer) {
    for (const auto& m : answer.stats()) {
      if (m.metric() != kNoiseMetric || m.probe().empty()) continue;
      const long flagged = std::lround(m.mean() * m.n());
      noise_counts[{m.sweep_point(), m.probe()}] =
          std::to_string(flagged) + "/" + std::to_string(m.n());
    }
  };
  const bool any_probe = std::any_of(stats.stats().begin(), stats.stats().end(),
                                     [](const v1::MetricStats& m) { return !m.probe().empty(); });
  if (FilterDropsNoise(a.metric) && any_probe) {
    v1::GetEnsembleStatsRequest noise_req = req;
    noise_req.set_metric(kNoiseMetric);
    v1::EnsembleStats noise_stats;
    auto noise_ctx = r.conn->Context(Timeout(c));
    const grpc::Status ns =
        r.conn->stub().GetEnsembleStats(noise_ctx.get(), noise_req, &noise_stats);
    if (!ns.ok()) return RpcFailed("GetEnsembleStats", ns, *r.conn, err);
    collect(noise_stats);
  } else {
    collect(stats);
  }
  if (!c.csv) {
    const auto& e = stats.ensemble();
    out << e.ensemble_id() << " '" << e.case_name() << "': " << Counts(e)
        << (e.done() ? "" : " (statistics are partial: n counts the runs so far)") << "\n\n";
  }
  Table t({"sweep_point", "sweep", "probe", "noise", "metric", "n", "mean", "std", "ci95_low",
           "ci95_high"});
  bool any_noise = false;
  for (const auto& m : stats.stats()) {
    std::string noise;
    if (const auto it = noise_counts.find({m.sweep_point(), m.probe()}); it != noise_counts.end()) {
      noise = it->second;
      any_noise = true;
    }
    t.Add({std::to_string(m.sweep_point()), SweepText(m.sweep()), CellOrDash(m.probe(), c.csv),
           CellOrDash(noise, c.csv), m.metric(), std::to_string(m.n()), Num(m.mean(), c.csv),
           Num(m.stddev(), c.csv), Num(m.ci95_low(), c.csv), Num(m.ci95_high(), c.csv)});
  }
  t.Print(out, c.csv);
  if (any_noise && !c.csv) {
    out << "\nnoise: k/n = in k of the n runs the probe's cluster statistics are not "
           "distinguishable from its noise null model (docs/analysis.md)\n";
  }
  return kExitOk;
}

struct DownloadArgs {
  std::string id;
  std::string out_path;
  std::uint32_t sweep_point = 0;
};

int Download(const Common& c, const DownloadArgs& a, std::ostream& out, std::ostream& err) {
  const IdKind kind = KindOf(a.id);
  if (kind == IdKind::kBad) return BadId(a.id, err);
  const auto parent = std::filesystem::absolute(a.out_path).parent_path();
  if (!std::filesystem::is_directory(parent)) {
    err << "riser: -o " << a.out_path << ": the folder " << parent.string() << " does not exist\n";
    return kExitBadInput;
  }
  auto r = Connect(c, err);
  if (!r.conn) return r.exit_code;
  v1::DownloadResultRequest req;
  if (kind == IdKind::kRun) {
    req.set_run_id(a.id);
  } else {
    req.set_ensemble_id(a.id);
    req.set_sweep_point(a.sweep_point);
  }
  auto ctx = r.conn->Context(std::max(Timeout(c), milliseconds(600000)));
  auto reader = r.conn->stub().DownloadResult(ctx.get(), req);
  const rpc::ReceiveResult got = rpc::ReceiveFile(*reader, a.out_path);
  if (!got.status.ok()) return RpcFailed("DownloadResult", got.status, *r.conn, err);
  if (!got.error.empty()) {
    err << "riser: DownloadResult: " << got.error << "; " << a.out_path << " not written\n";
    return kExitFailed;
  }
  if (c.json) {
    out << "{\"id\": \"" << a.id << "\", \"path\": \"" << a.out_path
        << "\", \"bytes\": " << got.digest.bytes << ", \"sha256\": \"" << got.digest.sha256
        << "\"}\n";
  } else {
    out << a.out_path << ": " << got.digest.bytes << " bytes, sha256 " << got.digest.sha256
        << " (verified)\n";
  }
  return kExitOk;
}

}  // namespace

// ------------------------------------------------------------------ registration

struct ServiceCommands::State {
  Common common;
  SubmitArgs submit;
  std::string status_id;
  WatchArgs watch;
  RunsArgs runs;
  std::string cancel_id;
  MetricsArgs metrics;
  std::uint32_t metrics_sweep_point = 0;
  CLI::Option* metrics_sweep_opt = nullptr;
  EnsembleArgs ensemble;
  DownloadArgs download;
  CLI::App* submit_cmd = nullptr;
  CLI::App* status_cmd = nullptr;
  CLI::App* watch_cmd = nullptr;
  CLI::App* runs_cmd = nullptr;
  CLI::App* cancel_cmd = nullptr;
  CLI::App* metrics_cmd = nullptr;
  CLI::App* ensemble_cmd = nullptr;
  CLI::App* download_cmd = nullptr;
};

namespace {

void AddConnectionFlags(CLI::App* cmd, Common& c, bool csv) {
  cmd->add_option("--server", c.server,
                  "server address host:port (default $RISER_SERVER, else 127.0.0.1:50051)")
      ->group("Connection");
  cmd->add_option("--token-file", c.token_file, "file holding the client token")
      ->group("Connection");
  cmd->add_option("--token", c.token,
                  "the client token (default $RISER_TOKEN or the file "
                  "$RISER_TOKEN_FILE)")
      ->group("Connection");
  cmd->add_option("--tls-ca", c.tls_ca, "PEM root certificates: connect with TLS")
      ->group("Connection");
  cmd->add_option("--timeout", c.timeout_s, "seconds to wait for each call (default 30)")
      ->group("Connection")
      ->check(CLI::PositiveNumber);
  auto* json = cmd->add_flag("--json", c.json, "machine-readable output (protobuf JSON)");
  if (csv) cmd->add_flag("--csv", c.csv, "the table as CSV")->excludes(json);
}

}  // namespace

ServiceCommands::ServiceCommands(CLI::App& app) : s_(std::make_unique<State>()) {
  auto& s = *s_;
  s.submit_cmd = app.add_subcommand(
      "submit", "Submit a case as an ensemble (seeds x sweep points) to riser-server");
  auto* cmd = s.submit_cmd;
  cmd->add_option("CASE", s.submit.case_path, "case file in protobuf text format")->required();
  cmd->add_option("--set", s.submit.overrides, "override a scalar field: path.to.field=value")
      ->take_all();
  auto* seeds = cmd->add_option("--seeds", s.submit.seeds,
                                "number of seeds: derived from the case's seed (default 1)")
                    ->check(CLI::PositiveNumber);
  cmd->add_option("--seed-list", s.submit.seed_list, "explicit seeds, comma-separated")
      ->delimiter(',')
      ->excludes(seeds);
  cmd->add_option("--sweep", s.submit.sweep,
                  "sweep a field: path=v1,v2,... (repeat for a Cartesian product)")
      ->allow_extra_args(false);
  cmd->add_option("--label", s.submit.label, "free text shown by `riser status`");
  cmd->add_option("--max-attempts", s.submit.max_attempts,
                  "attempts per run before it fails (default 3, at most 20)")
      ->check(CLI::Range(1u, 20u));
  cmd->add_option("--idempotency-key", s.submit.idempotency_key,
                  "a resubmission with the same key returns the first ensemble");
  AddConnectionFlags(cmd, s.common, false);

  s.status_cmd = app.add_subcommand(
      "status", "A run or an ensemble in detail, or (no ID) the recent ensembles and active runs");
  s.status_cmd->add_option("ID", s.status_id, "ens-<n> or run-<n>");
  AddConnectionFlags(s.status_cmd, s.common, true);

  s.watch_cmd = app.add_subcommand(
      "watch", "Follow a run (progress bar) or an ensemble until it ends: exit 0 succeeded, 3 not");
  s.watch_cmd->add_option("ID", s.watch.id, "ens-<n> or run-<n>")->required();
  s.watch_cmd->add_option("--interval-ms", s.watch.interval_ms, "update interval (default 500)")
      ->check(CLI::Range(50u, 60000u));
  s.watch_cmd->add_option("--max-wait", s.watch.max_wait_s,
                          "give up (exit 3) after this many seconds (default: no limit)");
  s.watch_cmd->add_option("--reconnect", s.watch.reconnect_s,
                          "keep retrying a lost server this many seconds (default 60)");
  AddConnectionFlags(s.watch_cmd, s.common, false);

  s.runs_cmd = app.add_subcommand("runs", "List runs, oldest first");
  s.runs_cmd->add_option("--ensemble", s.runs.ensemble, "only the runs of this ensemble");
  s.runs_cmd->add_option("--state", s.runs.states, "only runs in this state (repeatable)")
      ->allow_extra_args(false);
  AddConnectionFlags(s.runs_cmd, s.common, true);

  s.cancel_cmd =
      app.add_subcommand("cancel", "Cancel a run, or every unfinished run of an ensemble");
  s.cancel_cmd->add_option("ID", s.cancel_id, "ens-<n> or run-<n>")->required();
  AddConnectionFlags(s.cancel_cmd, s.common, false);

  s.metrics_cmd =
      app.add_subcommand("metrics", "Metric rows of the succeeded runs of a run or an ensemble");
  s.metrics_cmd->add_option("ID", s.metrics.id, "ens-<n> or run-<n>")->required();
  s.metrics_cmd->add_option("--probe", s.metrics.probe, "only this probe");
  s.metrics_cmd->add_option("--metric", s.metrics.metric, "only this metric");
  s.metrics_sweep_opt =
      s.metrics_cmd->add_option("--sweep-point", s.metrics_sweep_point, "only this sweep point");
  AddConnectionFlags(s.metrics_cmd, s.common, true);

  s.ensemble_cmd = app.add_subcommand(
      "ensemble", "Statistics over the seeds: n, mean, std, 95% CI per sweep point, probe, metric");
  s.ensemble_cmd->add_option("ID", s.ensemble.id, "ens-<n>")->required();
  s.ensemble_cmd->add_option("--probe", s.ensemble.probe, "only this probe");
  s.ensemble_cmd->add_option("--metric", s.ensemble.metric, "only this metric");
  AddConnectionFlags(s.ensemble_cmd, s.common, true);

  s.download_cmd = app.add_subcommand(
      "download", "Download a run's result HDF5 or an ensemble's average (verified by SHA-256)");
  s.download_cmd->add_option("ID", s.download.id, "run-<n> or ens-<n>")->required();
  s.download_cmd->add_option("-o,--out", s.download.out_path, "file to write")->required();
  s.download_cmd->add_option("--sweep-point", s.download.sweep_point,
                             "for an ensemble: which sweep point's average (default 0)");
  AddConnectionFlags(s.download_cmd, s.common, false);
}

ServiceCommands::~ServiceCommands() = default;

std::optional<int> ServiceCommands::Run(std::ostream& out, std::ostream& err) {
  auto& s = *s_;
  if (*s.submit_cmd) return Submit(s.common, s.submit, out, err);
  if (*s.status_cmd) return Status(s.common, s.status_id, out, err);
  if (*s.watch_cmd) return Watch(s.common, s.watch, out, err);
  if (*s.runs_cmd) return Runs(s.common, s.runs, out, err);
  if (*s.cancel_cmd) return Cancel(s.common, s.cancel_id, out, err);
  if (*s.metrics_cmd) {
    if (*s.metrics_sweep_opt) s.metrics.sweep_point = s.metrics_sweep_point;
    return Metrics(s.common, s.metrics, out, err);
  }
  if (*s.ensemble_cmd) return EnsembleStats(s.common, s.ensemble, out, err);
  if (*s.download_cmd) return Download(s.common, s.download, out, err);
  return std::nullopt;
}

}  // namespace riser::client
