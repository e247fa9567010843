// End-to-end tests of the service with real processes: a riser-server on a random
// loopback port, riser-worker processes leasing from it, and the `riser` CLI driving it. Every
// child runs in its own process group, which TearDown kills, so a failed test leaves nothing
// behind; the files of a test live under RISER_E2E_DIR/<test name>.
#include <fcntl.h>
#include <google/protobuf/util/json_util.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "analysis/statistics.h"
#include "case_probes.h"
#include "result_compare.h"
#include "riser/v1/service.pb.h"
#include "store/h5_file.h"
#include "worker/result_metrics.h"

extern char** environ;

namespace {

namespace fs = std::filesystem;
namespace v1 = riser::v1;
using Clock = std::chrono::steady_clock;

const std::string kCase = std::string(RISER_SOURCE_DIR) + "/cases/riser_demo.textproto";

// The demo riser cut down to ~1 s of wall time per run on one core: 10 x 30 cells, 0.3 m tall,
// 0.3 s simulated (1500 steps), sampling from 0.1 s.
std::vector<std::string> SmallCase(double end_s = 0.3) {
  char end[32];
  std::snprintf(end, sizeof end, "%g", end_s);
  std::vector<std::string> args = {"--set", "grid.nx=10",
                                   "--set", "grid.ny=30",
                                   "--set", "geometry.height_m=0.3",
                                   "--set", std::string("time.end_s=") + end,
                                   "--set", "time.averaging_start_s=0.1",
                                   "--set", "output.snapshot_interval_s=0.1"};
  for (const auto& o : riser::testing::CaseProbesWithin(0.08, 0.3)) {
    args.push_back("--set");
    args.push_back(o);
  }
  return args;
}

std::string ReadAll(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Starts `args` in a new process group with stdout and stderr appended to the given files.
pid_t Spawn(const std::vector<std::string>& args, const fs::path& out, const fs::path& err,
            const std::map<std::string, std::string>& env = {}) {
  std::vector<std::string> env_strings;
  for (char** e = environ; *e != nullptr; ++e) {
    const std::string kv = *e;
    const std::string key = kv.substr(0, kv.find('='));
    if (env.count(key) == 0 && key.rfind("RISER_", 0) != 0) env_strings.push_back(kv);
  }
  for (const auto& [k, v] : env) env_strings.push_back(k + "=" + v);
  std::vector<char*> argv, envp;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  for (const auto& e : env_strings) envp.push_back(const_cast<char*>(e.c_str()));
  envp.push_back(nullptr);
  const std::string out_s = out.string(), err_s = err.string();
  const pid_t pid = fork();
  if (pid == 0) {
    setpgid(0, 0);
    const int in = open("/dev/null", O_RDONLY);
    const int o = open(out_s.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    const int e = open(err_s.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    if (in < 0 || o < 0 || e < 0) _exit(126);
    dup2(in, 0);
    dup2(o, 1);
    dup2(e, 2);
    execve(argv[0], argv.data(), envp.data());
    _exit(127);
  }
  if (pid > 0) setpgid(pid, pid);
  return pid;
}

// Waits up to `timeout_s` for the child; its exit code (128 + signal when killed), or nullopt.
std::optional<int> WaitFor(pid_t pid, double timeout_s) {
  const auto until = Clock::now() + std::chrono::duration<double>(timeout_s);
  while (true) {
    int status = 0;
    const pid_t r = waitpid(pid, &status, WNOHANG);
    if (r == pid) {
      if (WIFEXITED(status)) return WEXITSTATUS(status);
      if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
      return -1;
    }
    if (r < 0) return -1;
    if (Clock::now() > until) return std::nullopt;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

struct CmdResult {
  int exit_code = -1;
  std::string out;
  std::string err;
};

std::string Tail(const std::string& text, std::size_t lines) {
  std::size_t start = text.size();
  for (std::size_t n = 0; n <= lines && start > 0; ++n) {
    const std::size_t nl = text.rfind('\n', start - 1);
    if (nl == std::string::npos) return text;
    start = nl;
  }
  return start < text.size() ? text.substr(start + 1) : text;
}

template <class M>
M ParseJson(const std::string& text) {
  M m;
  google::protobuf::util::JsonParseOptions o;
  o.ignore_unknown_fields = true;
  const auto s = google::protobuf::util::JsonStringToMessage(text, &m, o);
  EXPECT_TRUE(s.ok()) << s.ToString() << "\nin: " << text;
  return m;
}

class E2E : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::path(RISER_E2E_DIR) / info->name();
    fs::remove_all(dir_);
    fs::create_directories(dir_ / "logs");
    client_tokens_ = (dir_ / "client.tokens").string();
    worker_tokens_ = (dir_ / "worker.tokens").string();
    std::ofstream(client_tokens_) << "# e2e client\nclient-token-0123456789abcdef\n";
    std::ofstream(worker_tokens_) << "worker-token-0123456789abcdef\n";
  }

  void TearDown() override {
    for (const auto& [name, pid] : children_) kill(-pid, SIGKILL);
    for (const auto& [name, pid] : children_) WaitFor(pid, 10);
    if (HasFailure()) {
      for (const auto& entry : fs::directory_iterator(dir_ / "logs")) {
        std::cerr << "----- " << entry.path().filename().string() << " (tail)\n"
                  << Tail(ReadAll(entry.path()), 25) << "\n";
      }
    }
  }

  fs::path Log(const std::string& name) const { return dir_ / "logs" / (name + ".log"); }

  // riser-server on 127.0.0.1:`port` (0: any free port); returns once it listens.
  void StartServer(int port = 0, int lease_seconds = 3,
                   const std::vector<std::string>& extra = {}) {
    const fs::path port_file = dir_ / "server.port";
    fs::remove(port_file);
    std::vector<std::string> args = {RISER_SERVER_BIN,
                                     "--listen",
                                     "127.0.0.1:" + std::to_string(port),
                                     "--port-file",
                                     port_file.string(),
                                     "--data",
                                     (dir_ / "data").string(),
                                     "--client-token-file",
                                     client_tokens_,
                                     "--worker-token-file",
                                     worker_tokens_,
                                     "--lease-seconds",
                                     std::to_string(lease_seconds)};
    args.insert(args.end(), extra.begin(), extra.end());
    const pid_t pid = Spawn(args, Log("server"), Log("server"));
    ASSERT_GT(pid, 0);
    children_["server"] = pid;
    const auto until = Clock::now() + std::chrono::seconds(30);
    while (!fs::exists(port_file)) {
      ASSERT_FALSE(WaitFor(pid, 0).has_value()) << "riser-server exited:\n"
                                                << ReadAll(Log("server"));
      ASSERT_LT(Clock::now(), until) << "riser-server did not write its port file";
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    port_ = std::stoi(ReadAll(port_file));
    ASSERT_GT(port_, 0);
    address_ = "127.0.0.1:" + std::to_string(port_);
  }

  void KillServer() {
    kill(-children_.at("server"), SIGKILL);
    WaitFor(children_.at("server"), 10);
    children_.erase("server");
  }

  void StartWorker(const std::string& name) {
    const pid_t pid = Spawn({RISER_WORKER_BIN, "--server", address_, "--token-file", worker_tokens_,
                             "--threads", "1", "--worker-id", name, "--work-dir",
                             (dir_ / ("work-" + name)).string(), "--poll-ms", "1000", "--quiet"},
                            Log(name), Log(name));
    ASSERT_GT(pid, 0);
    children_[name] = pid;
  }

  // Runs a process to its end (killed after timeout_s: exit code -1).
  CmdResult Run(const std::vector<std::string>& args, double timeout_s = 60,
                const std::map<std::string, std::string>& env = {}) {
    const std::string tag = std::to_string(++commands_);
    const fs::path out = dir_ / "logs" / ("cmd" + tag + ".out");
    const fs::path err = dir_ / "logs" / ("cmd" + tag + ".err");
    {
      std::ofstream(dir_ / "logs" / ("cmd" + tag + ".args")) << [&] {
        std::string s;
        for (const auto& a : args) s += a + " ";
        return s;
      }() << "\n";
    }
    const pid_t pid = Spawn(args, out, err, env);
    CmdResult r;
    if (pid <= 0) return r;
    const std::string name = "cmd" + tag;
    children_[name] = pid;
    const auto code = WaitFor(pid, timeout_s);
    if (!code) kill(-pid, SIGKILL), WaitFor(pid, 10);
    children_.erase(name);
    r.exit_code = code.value_or(-1);
    r.out = ReadAll(out);
    r.err = ReadAll(err);
    return r;
  }

  // `riser ARGS --server ADDR --token-file F`.
  CmdResult Riser(std::vector<std::string> args, double timeout_s = 60) {
    args.insert(args.begin(), RISER_CLI_BIN);
    args.insert(args.end(), {"--server", address_, "--token-file", client_tokens_});
    return Run(args, timeout_s);
  }

  CmdResult RiserOk(const std::vector<std::string>& args, double timeout_s = 60) {
    CmdResult r = Riser(args, timeout_s);
    EXPECT_EQ(r.exit_code, 0) << "riser " << args.front() << ":\n" << r.out << r.err;
    return r;
  }

  v1::SubmitEnsembleResponse Submit(int seeds, double end_s = 0.3) {
    std::vector<std::string> args = {"submit", kCase,     "--seeds", std::to_string(seeds),
                                     "--json", "--label", "e2e"};
    for (const auto& s : SmallCase(end_s)) args.push_back(s);
    const CmdResult r = RiserOk(args);
    auto resp = ParseJson<v1::SubmitEnsembleResponse>(r.out);
    EXPECT_EQ(resp.run_ids_size(), seeds);
    return resp;
  }

  v1::Run GetRun(const std::string& id) {
    return ParseJson<v1::Run>(RiserOk({"status", id, "--json"}).out);
  }

  // Polls the run until `pred` holds (fails the test after timeout_s).
  template <class Pred>
  v1::Run WaitRun(const std::string& id, Pred pred, double timeout_s, const std::string& what) {
    const auto until = Clock::now() + std::chrono::duration<double>(timeout_s);
    while (true) {
      const v1::Run r = GetRun(id);
      if (pred(r)) return r;
      if (Clock::now() > until || HasFailure()) {
        ADD_FAILURE() << id << ": not " << what << " after " << timeout_s
                      << " s: " << r.ShortDebugString();
        return r;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  }

  // Runs the case locally with riser-worker --case and the given seed.
  std::string LocalRun(std::uint64_t seed, double end_s, const std::string& name) {
    const std::string out = (dir_ / name).string();
    std::vector<std::string> args = {RISER_WORKER_BIN,     "--case", kCase, "--seed",
                                     std::to_string(seed), "--out",  out,   "--quiet"};
    for (const auto& s : SmallCase(end_s)) args.push_back(s);
    const CmdResult r = Run(args, 120);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return out;
  }

  static int CompareH5(const std::string& a, const std::string& b) {
    return riser::testing::CompareResults(a, b);
  }

  fs::path dir_;
  std::string client_tokens_, worker_tokens_;
  int port_ = 0;
  std::string address_;
  std::map<std::string, pid_t> children_;
  int commands_ = 0;
};

// Student's t quantile t(0.975, dof): the project's, checked against the exact values for the
// sizes used (the project tabulates 6 decimals).
double T975(unsigned dof) {
  static const double kExact[] = {0, 12.7062047, 4.30265273, 3.18244631, 2.77644511};
  const double t = riser::analysis::StudentT975(dof);
  EXPECT_NEAR(t, kExact[dof], 1e-6);
  return t;
}

bool Near(double a, double b) { return std::abs(a - b) <= 1e-9 * std::max(1.0, std::abs(b)); }

// Checks the server's ensemble statistics against the ones recomputed from the per-run rows.
// Every metric comes from expected_n runs, except the frequencies that a run reports only where
// they are significant (the dominant frequencies, the wavelet cluster frequency), which come from
// at most that many.
void ExpectStatsMatchRows(const v1::EnsembleStats& stats, const v1::QueryMetricsResponse& rows,
                          unsigned expected_n) {
  std::map<std::tuple<unsigned, std::string, std::string>, std::vector<double>> groups;
  for (const auto& row : rows.rows()) {
    groups[{row.sweep_point(), row.probe(), row.metric()}].push_back(row.value());
  }
  ASSERT_FALSE(groups.empty());
  EXPECT_EQ(static_cast<std::size_t>(stats.stats_size()), groups.size());
  for (const auto& m : stats.stats()) {
    SCOPED_TRACE(m.probe() + "/" + m.metric());
    const auto it = groups.find({m.sweep_point(), m.probe(), m.metric()});
    ASSERT_NE(it, groups.end());
    const auto& x = it->second;
    const bool optional = m.metric() == "dominant_hz" || m.metric() == "periodogram_dominant_hz" ||
                          m.metric() == "wavelet_cluster_hz";
    if (optional) {
      ASSERT_LE(x.size(), expected_n);
    } else {
      ASSERT_EQ(x.size(), expected_n);
    }
    EXPECT_EQ(m.n(), x.size());
    double mean = 0;
    for (double v : x) mean += v;
    mean /= x.size();
    double ss = 0;
    for (double v : x) ss += (v - mean) * (v - mean);
    const double sd = x.size() > 1 ? std::sqrt(ss / (x.size() - 1)) : 0.0;
    const double half = x.size() > 1 ? T975(x.size() - 1) * sd / std::sqrt(double(x.size())) : 0;
    EXPECT_TRUE(Near(m.mean(), mean)) << m.mean() << " vs " << mean;
    EXPECT_TRUE(Near(m.stddev(), sd)) << m.stddev() << " vs " << sd;
    EXPECT_TRUE(Near(m.ci95_low(), mean - half)) << m.ci95_low() << " vs " << mean - half;
    EXPECT_TRUE(Near(m.ci95_high(), mean + half)) << m.ci95_high() << " vs " << mean + half;
  }
}

// (a) A 3-seed ensemble on 2 workers: it succeeds, its metrics are queryable and equal the result
// files', the ensemble statistics equal the ones recomputed from the rows, and a downloaded result
// has the bits of a local run with the run's seed.
TEST_F(E2E, EnsembleOfThreeSeedsOnTwoWorkers) {
  ASSERT_NO_FATAL_FAILURE(StartServer());
  ASSERT_NO_FATAL_FAILURE(StartWorker("w1"));
  ASSERT_NO_FATAL_FAILURE(StartWorker("w2"));
  const auto sub = Submit(3);
  const std::string ens = sub.ensemble_id();
  ASSERT_EQ(RiserOk({"watch", ens, "--max-wait", "90"}, 100).exit_code, 0);

  const auto e = ParseJson<v1::Ensemble>(RiserOk({"status", ens, "--json"}).out);
  EXPECT_TRUE(e.done());
  EXPECT_EQ(e.succeeded(), 3u);
  EXPECT_EQ(e.label(), "e2e");

  const auto rows = ParseJson<v1::QueryMetricsResponse>(RiserOk({"metrics", ens, "--json"}).out);
  std::set<std::string> runs, metrics;
  for (const auto& r : rows.rows()) {
    runs.insert(r.run_id());
    metrics.insert(r.metric());
  }
  EXPECT_EQ(runs.size(), 3u);
  for (const char* m :
       {"count", "time_fraction", "frequency_hz", "mean_duration_s", "mean_eps_s_in_cluster",
        "threshold", "noise_dominated", "null_frequency_hz", "null_time_fraction",
        "dispersion_index", "mean_parcels", "mean_eps_s", "std_eps_s", "wall_time_s", "steps",
        "mass_balance_error"}) {
    EXPECT_TRUE(metrics.count(m)) << m;
  }
  // Filters.
  const auto one = ParseJson<v1::QueryMetricsResponse>(
      RiserOk({"metrics", ens, "--probe", "wall_y10", "--metric", "frequency_hz", "--json"}).out);
  EXPECT_EQ(one.rows_size(), 3);
  for (const auto& r : one.rows()) EXPECT_EQ(r.metric(), "frequency_hz");
  const auto csv = RiserOk({"metrics", ens, "--metric", "threshold", "--csv"});
  EXPECT_EQ(csv.out.rfind("run,sweep_point,seed,probe,noise,metric,value\n", 0), 0u) << csv.out;
  // The seeds of this ensemble are all above 2^63 (SplitMix64 of the demo's seed 1: run 0's is
  // 10451216379200822465): shown exactly, never as a negative int64 or in floating point.
  const v1::Run first = GetRun(sub.run_ids(0));
  ASSERT_EQ(first.seed(), 10451216379200822465ull);
  const std::string digits = "10451216379200822465";
  EXPECT_NE(csv.out.find(sub.run_ids(0) + ",0," + digits + ","), std::string::npos) << csv.out;
  EXPECT_NE(RiserOk({"status", sub.run_ids(0), "--json"}).out.find("\"" + digits + "\""),
            std::string::npos)
      << "protobuf JSON writes a uint64 as its decimal string";
  EXPECT_NE(RiserOk({"runs", "--ensemble", ens}).out.find(digits), std::string::npos);

  const auto stats = ParseJson<v1::EnsembleStats>(RiserOk({"ensemble", ens, "--json"}).out);
  ExpectStatsMatchRows(stats, rows, 3);
  const auto table = RiserOk({"ensemble", ens});
  EXPECT_NE(table.out.find("ci95_low"), std::string::npos) << table.out;

  // The result of one run: downloaded, verified, equal to its metric rows and to a local run.
  const std::string run_id = sub.run_ids(1);
  const v1::Run run = GetRun(run_id);
  EXPECT_EQ(run.state(), v1::SUCCEEDED);
  const std::string got = (dir_ / "downloaded.h5").string();
  RiserOk({"download", run_id, "-o", got});
  ASSERT_TRUE(fs::exists(got));
  EXPECT_EQ(fs::file_size(got), run.result_bytes());
  std::multiset<std::tuple<std::string, std::string, double>> from_file, from_server;
  for (const auto& m : riser::worker::MetricsFromResult(got)) {
    from_file.insert({m.probe(), m.metric(), m.value()});
  }
  for (const auto& r : rows.rows()) {
    if (r.run_id() == run_id) from_server.insert({r.probe(), r.metric(), r.value()});
  }
  EXPECT_EQ(from_file, from_server);
  const std::string local = LocalRun(run.seed(), 0.3, "local.h5");
  EXPECT_EQ(CompareH5(got, local), 0) << "the service's result differs from a local run";
  EXPECT_EQ(riser::store::H5Reader(got).ReadUint64Attribute("/", "seed"), run.seed());

  // Both the downloaded run and the downloaded average reproduce from their own files.
  const auto again = Run({RISER_CLI_BIN, "reproduce", got, "--quiet"}, 120);
  EXPECT_EQ(again.exit_code, 0) << again.out << again.err;
  EXPECT_NE(again.out.find("identical"), std::string::npos) << again.out;
  const std::string average = (dir_ / "average.h5").string();
  RiserOk({"download", ens, "-o", average});
  const auto mean = Run({RISER_CLI_BIN, "reproduce", average, "--jobs", "2", "--quiet"}, 240);
  EXPECT_EQ(mean.exit_code, 0) << mean.out << mean.err;
  EXPECT_NE(mean.out.find("the average of 3 run(s)"), std::string::npos) << mean.out;
}

// (b) kill -9 of the worker holding a run: the lease expires and the other worker completes it.
TEST_F(E2E, KilledWorkerRunCompletesOnTheOtherAfterLeaseExpiry) {
  ASSERT_NO_FATAL_FAILURE(StartServer(0, 3));
  ASSERT_NO_FATAL_FAILURE(StartWorker("w1"));
  ASSERT_NO_FATAL_FAILURE(StartWorker("w2"));
  // Long enough for a heartbeat after the first (about 3 s of wall clock; see test (c)).
  const auto sub = Submit(1, 6.0);
  const std::string id = sub.run_ids(0);
  const v1::Run running = WaitRun(
      id, [](const v1::Run& r) { return r.state() == v1::RUNNING && r.progress().step() > 50; }, 60,
      "running");
  ASSERT_FALSE(HasFailure());
  const std::string victim = running.worker_id();
  ASSERT_TRUE(children_.count(victim)) << victim;
  kill(-children_.at(victim), SIGKILL);
  WaitFor(children_.at(victim), 10);
  children_.erase(victim);
  ASSERT_EQ(RiserOk({"watch", id, "--max-wait", "90"}, 100).exit_code, 0);
  const v1::Run done = GetRun(id);
  EXPECT_EQ(done.state(), v1::SUCCEEDED);
  ASSERT_EQ(done.attempts_size(), 2) << done.ShortDebugString();
  EXPECT_EQ(done.attempts(0).worker_id(), victim);
  EXPECT_EQ(done.attempts(0).outcome(), "lease expired");
  EXPECT_NE(done.attempts(1).worker_id(), victim);
  EXPECT_EQ(done.attempts(1).outcome(), "succeeded");
}

// (b) kill -9 of the server mid-ensemble and a restart on the same data and port: nothing is lost
// and the ensemble completes.
TEST_F(E2E, KilledServerRestartsAndTheEnsembleCompletes) {
  ASSERT_NO_FATAL_FAILURE(StartServer(0, 10));
  ASSERT_NO_FATAL_FAILURE(StartWorker("w1"));
  ASSERT_NO_FATAL_FAILURE(StartWorker("w2"));
  const auto sub = Submit(4, 0.9);  // long enough that runs are still going when one succeeds
  const std::string ens = sub.ensemble_id();
  // Wait for one run to succeed (its upload committed) while others are still to come.
  const auto until = Clock::now() + std::chrono::seconds(60);
  v1::Ensemble e;
  do {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    e = ParseJson<v1::Ensemble>(RiserOk({"status", ens, "--json"}).out);
    ASSERT_LT(Clock::now(), until) << "no run succeeded: " << e.ShortDebugString();
  } while (e.succeeded() < 1);
  ASSERT_LT(e.succeeded(), 4u) << "the ensemble finished before the server could be killed";
  // A watcher started before the crash rides it out and sees the ensemble complete.
  const pid_t watch = Spawn({RISER_CLI_BIN, "watch", ens, "--max-wait", "90", "--server", address_,
                             "--token-file", client_tokens_},
                            Log("watch"), Log("watch"));
  children_["watch"] = watch;
  const auto first_line = Clock::now() + std::chrono::seconds(30);
  while (ReadAll(Log("watch")).find('\n') == std::string::npos) {  // it has reached the server
    ASSERT_LT(Clock::now(), first_line) << "riser watch printed nothing";
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  const int port = port_;
  KillServer();
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  ASSERT_NO_FATAL_FAILURE(StartServer(port, 10));
  ASSERT_EQ(port_, port);
  const auto watched = WaitFor(watch, 100);
  children_.erase("watch");
  ASSERT_TRUE(watched.has_value()) << "riser watch did not end";
  EXPECT_EQ(*watched, 0) << ReadAll(Log("watch"));
  // It saw the end, which came after the restart (at most 3 runs had succeeded before the kill).
  // The 1 s outage is within the channel's retry policy (about 3 s), so it need not have printed
  // "reconnecting"; longer outages do (cli.md).
  EXPECT_NE(ReadAll(Log("watch")).find("all 4 run(s) succeeded"), std::string::npos)
      << ReadAll(Log("watch"));
  e = ParseJson<v1::Ensemble>(RiserOk({"status", ens, "--json"}).out);
  EXPECT_EQ(e.total(), 4u);
  EXPECT_EQ(e.succeeded(), 4u);
  const auto rows = ParseJson<v1::QueryMetricsResponse>(RiserOk({"metrics", ens, "--json"}).out);
  std::set<std::string> runs;
  for (const auto& r : rows.rows()) runs.insert(r.run_id());
  EXPECT_EQ(runs.size(), 4u);
  const auto stats = ParseJson<v1::EnsembleStats>(RiserOk({"ensemble", ens, "--json"}).out);
  ExpectStatsMatchRows(stats, rows, 4);
}

// (c) SIGTERM of a worker mid-run: it finishes the step, checkpoints and releases the run; another
// worker restarts from the checkpoint and the result has the bits of an uninterrupted run.
TEST_F(E2E, SigtermedWorkerReleasesWithCheckpointAndTheResultIsUnchanged) {
  ASSERT_NO_FATAL_FAILURE(StartServer(0, 3));
  ASSERT_NO_FATAL_FAILURE(StartWorker("w1"));
  // 6 s of simulated time: several heartbeats (one a second with --lease-seconds 3) must report
  // progress before the run ends, even on an idle machine. The small case runs about 10,000 steps
  // per wall-clock second, 5,000 per simulated second: 2 s once ended between the first heartbeat
  // and the second.
  const auto sub = Submit(1, 6.0);
  const std::string id = sub.run_ids(0);
  WaitRun(
      id, [](const v1::Run& r) { return r.state() == v1::RUNNING && r.progress().step() > 300; },
      60, "running");
  ASSERT_FALSE(HasFailure());
  kill(children_.at("w1"), SIGTERM);
  const auto code = WaitFor(children_.at("w1"), 30);
  ASSERT_TRUE(code.has_value()) << "the worker did not stop after SIGTERM";
  EXPECT_EQ(*code, 0);
  children_.erase("w1");
  const v1::Run released = GetRun(id);
  EXPECT_EQ(released.state(), v1::QUEUED) << released.ShortDebugString();
  ASSERT_GE(released.attempts_size(), 1);
  EXPECT_EQ(released.attempts(0).outcome(), "released");
  EXPECT_GT(released.progress().step(), 300u);
  EXPECT_NE(ReadAll(Log("w1")).find("released with its checkpoint"), std::string::npos);

  ASSERT_NO_FATAL_FAILURE(StartWorker("w2"));
  ASSERT_EQ(RiserOk({"watch", id, "--max-wait", "90"}, 100).exit_code, 0);
  EXPECT_NE(ReadAll(Log("w2")).find("from its checkpoint"), std::string::npos);
  const v1::Run done = GetRun(id);
  const std::string got = (dir_ / "resumed.h5").string();
  RiserOk({"download", id, "-o", got});
  const std::string local = LocalRun(done.seed(), 6.0, "uninterrupted.h5");
  EXPECT_EQ(CompareH5(got, local), 0) << "the resumed run differs from an uninterrupted one";
}

// (d) Exit codes and messages: 2 for an invalid case (every violation printed), an unknown or
// malformed id, a refused token; 3 when the server cannot be reached or a watched run did not
// succeed.
TEST_F(E2E, CliExitCodesAndMessages) {
  ASSERT_NO_FATAL_FAILURE(StartServer());
  std::vector<std::string> bad = {"submit", kCase,      "--set", "particles.diameter_m=-1",
                                  "--set",  "grid.nx=0"};
  CmdResult r = Riser(bad);
  EXPECT_EQ(r.exit_code, 2) << r.out << r.err;
  EXPECT_NE(r.err.find("INVALID_ARGUMENT"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("particles.diameter_m"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("grid.nx"), std::string::npos) << r.err;
  r = Riser({"submit", kCase, "--set", "no.such.field=1"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("no.such.field"), std::string::npos) << r.err;
  r = Riser({"submit", kCase, "--sweep", "gas.superficial_velocity_m_s"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--sweep"), std::string::npos) << r.err;

  for (const char* id : {"run-999999", "ens-999999"}) {
    r = Riser({"status", id});
    EXPECT_EQ(r.exit_code, 2) << id << ": " << r.err;
    EXPECT_NE(r.err.find("NOT_FOUND"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(id), std::string::npos) << r.err;
  }
  r = Riser({"download", "run-999999", "-o", (dir_ / "x.h5").string()});
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_FALSE(fs::exists(dir_ / "x.h5"));
  r = Riser({"status", "bogus-1"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("bogus-1"), std::string::npos) << r.err;

  // Tokens: a wrong token is UNAUTHENTICATED (2); a client token cannot lease (2).
  r = Run({RISER_CLI_BIN, "status", "--server", address_, "--token", "wrong-token-0123456789"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("UNAUTHENTICATED"), std::string::npos) << r.err;
  r = Run({RISER_WORKER_BIN, "--server", address_, "--token-file", client_tokens_, "--once",
           "--poll-ms", "100"},
          30);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("PERMISSION_DENIED"), std::string::npos) << r.err;

  // Unreachable server: 3, naming the address.
  r = Run({RISER_CLI_BIN, "status", "--server", "127.0.0.1:1", "--token-file", client_tokens_});
  EXPECT_EQ(r.exit_code, 3) << r.err;
  EXPECT_NE(r.err.find("UNAVAILABLE"), std::string::npos) << r.err;
  // The address and the token from the environment.
  r = Run({RISER_CLI_BIN, "status", "--json"}, 30,
          {{"RISER_SERVER", address_}, {"RISER_TOKEN_FILE", client_tokens_}});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  r = Run({RISER_CLI_BIN, "status"}, 30, {{"RISER_SERVER", address_}});
  EXPECT_EQ(r.exit_code, 2) << "no token anywhere";

  // A cancelled ensemble (no worker runs it): watch exits 3.
  const auto sub = Submit(2);
  RiserOk({"cancel", sub.ensemble_id()});
  r = Riser({"watch", sub.ensemble_id(), "--max-wait", "20"}, 30);
  EXPECT_EQ(r.exit_code, 3) << r.out << r.err;
  r = Riser({"watch", sub.run_ids(0), "--max-wait", "20"}, 30);
  EXPECT_EQ(r.exit_code, 3) << r.out << r.err;
  EXPECT_EQ(GetRun(sub.run_ids(0)).state(), v1::CANCELLED);
  r = Riser({"cancel", sub.run_ids(0)});
  EXPECT_EQ(r.exit_code, 2) << "cancelling a finished run is FAILED_PRECONDITION: " << r.err;
  const auto listed = ParseJson<v1::ListRunsResponse>(
      RiserOk({"runs", "--ensemble", sub.ensemble_id(), "--state", "cancelled", "--json"}).out);
  EXPECT_EQ(listed.runs_size(), 2);
}

// TLS: with the server's certificate as root, the CLI and a worker talk to a TLS server; without
// it the CLI cannot connect (3).
TEST_F(E2E, TlsServerWithCaFileForCliAndWorker) {
  const std::string cert = (dir_ / "cert.pem").string(), key = (dir_ / "key.pem").string();
  const CmdResult gen = Run({"/usr/bin/openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes",
                             "-keyout", key, "-out", cert, "-days", "1", "-subj", "/CN=localhost",
                             "-addext", "subjectAltName=IP:127.0.0.1,DNS:localhost"},
                            60);
  ASSERT_EQ(gen.exit_code, 0) << gen.err;
  ASSERT_NO_FATAL_FAILURE(StartServer(0, 3, {"--tls-cert", cert, "--tls-key", key}));
  CmdResult r = Riser({"status"});
  EXPECT_EQ(r.exit_code, 3) << "plaintext to a TLS server: " << r.err;
  r = Riser({"status", "--tls-ca", cert});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  r = Riser({"status", "--tls-ca", (dir_ / "missing.pem").string()});
  EXPECT_EQ(r.exit_code, 2) << r.err;
  std::vector<std::string> submit = {"submit", kCase, "--seeds", "1", "--tls-ca", cert, "--json"};
  for (const auto& s : SmallCase()) submit.push_back(s);
  const auto sub = ParseJson<v1::SubmitEnsembleResponse>(RiserOk(submit).out);
  ASSERT_EQ(sub.run_ids_size(), 1);
  r = Run({RISER_WORKER_BIN, "--server", address_, "--token-file", worker_tokens_, "--tls-ca", cert,
           "--once", "--quiet", "--work-dir", (dir_ / "work-tls").string()},
          120);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  r = Riser({"status", sub.run_ids(0), "--tls-ca", cert, "--json"});
  EXPECT_EQ(ParseJson<v1::Run>(r.out).state(), v1::SUCCEEDED) << r.out;
}

}  // namespace
