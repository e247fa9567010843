#include "worker/reproduce.h"

#include <hdf5.h>
#include <unistd.h>

#include <atomic>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <ostream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "casespec/case_file.h"
#include "store/ensemble_h5.h"
#include "store/h5_compare.h"
#include "store/h5_file.h"
#include "store/run_ids.h"
#include "worker/local_run.h"
#include "worker/result_writer.h"

namespace riser::worker {
namespace {

namespace fs = std::filesystem;

// What a result says about how it was made (its root attributes).
struct Stored {
  std::string case_text;
  std::string case_sha256;
  std::string solver_version;
  std::string build_isa;  // empty in files that predate the attribute
  std::uint64_t seed = 0;
  std::uint64_t steps = 0;
};

// A private folder for the re-run's files, removed with everything in it.
class TempFolder {
 public:
  TempFolder() {
    std::string pattern = (fs::temp_directory_path() / "riser-reproduce-XXXXXX").string();
    if (::mkdtemp(pattern.data()) == nullptr) {
      throw std::runtime_error("cannot create a temporary folder under " +
                               fs::temp_directory_path().string());
    }
    path_ = pattern;
  }
  ~TempFolder() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  TempFolder(const TempFolder&) = delete;
  TempFolder& operator=(const TempFolder&) = delete;
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

bool IsBaseline(const std::string& isa) {
  return isa.empty() || isa == "x86-64" || isa == "compiler default";
}

// Why a file that HDF5 does not open is not readable (after H5Reader, which silenced HDF5).
std::string UnreadableReason(const std::string& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return "no such file";
  if (H5Fis_hdf5(path.c_str()) <= 0) {
    return "not an HDF5 file (no HDF5 signature), so not a riser result";
  }
  return "an HDF5 file that does not open: truncated or damaged (" +
         std::to_string(fs::file_size(path, ec)) + " bytes)";
}

// Reads the identity attributes of a run's result; throws H5Error naming the missing one.
Stored ReadStored(const store::H5Reader& r) {
  Stored s;
  s.case_text = r.ReadStringAttribute("/", "case_textproto");
  s.case_sha256 = r.ReadStringAttribute("/", "case_sha256");
  s.solver_version = r.ReadStringAttribute("/", "solver_version");
  if (r.HasAttribute("/", "build_isa")) s.build_isa = r.ReadStringAttribute("/", "build_isa");
  s.seed = r.ReadUint64Attribute("/", "seed");
  s.steps = r.ReadUint64Attribute("/", "steps");
  return s;
}

// Why this build cannot reproduce bits a build of `stored` made, or "" when it can.
std::string VersionRefusal(const std::string& path, const std::string& solver_version,
                           const std::string& build_isa) {
  if (solver_version != kSolverVersion) {
    return path + " was written by " + solver_version + "; this is " + kSolverVersion +
           ": a result reproduces only with the solver version that wrote it";
  }
  if (!SameBitsAcrossLevels(build_isa, BuildIsa())) {
    return path + " was written by a " + (build_isa.empty() ? "baseline" : build_isa) +
           " build; this is a " + BuildIsa() +
           " build, whose bits differ from it by design (docs/determinism.md): reproduce it "
           "with a build at its level (cmake -DRISER_ISA=...)";
  }
  return "";
}

store::H5CompareOptions ReproduceCompareOptions() {
  store::H5CompareOptions o = store::ResultCompareOptions();
  o.skip_attributes.push_back("/@build_isa");  // the levels were checked to share their bits
  return o;
}

// Prints the verdict of comparing the stored file with the re-run's; returns the exit code.
int Verdict(const std::string& stored, const std::string& rerun, std::ostream& out,
            std::ostream& err) {
  store::H5Comparison c;
  try {
    c = store::CompareH5Files(stored, rerun, ReproduceCompareOptions());
  } catch (const store::H5Error& e) {
    err << "riser reproduce: " << e.what() << "\n";
    return kReproduceFailed;
  }
  if (c.identical()) {
    out << "identical: all " << c.entries_compared
        << " groups, datasets and attributes have the same bits (the wall-clock ones, "
           "/@wall_time_s and /timings, are not compared)\n";
    return kReproduceIdentical;
  }
  std::size_t datasets = 0;
  for (const auto& m : c.mismatches) datasets += m.is_dataset ? 1 : 0;
  out << "differs: " << store::Describe(*c.first(), "the stored file", "the re-run") << "\n"
      << "  " << c.mismatches.size() << " of " << c.entries_compared << " entries differ ("
      << datasets << " dataset(s)); the first ones:\n";
  for (std::size_t k = 0; k < c.mismatches.size() && k < 10; ++k) {
    out << "  " << c.mismatches[k].entry << ": " << c.mismatches[k].what << "\n";
  }
  return kReproduceDiffers;
}

int ReproduceRun(const ReproduceOptions& o, const Stored& s, std::ostream& out, std::ostream& err) {
  const auto parsed = casespec::ParseCaseText(s.case_text, o.path);
  if (!parsed.ok()) {
    err << "riser reproduce: " << o.path << ": its case_textproto does not parse:\n";
    for (const auto& e : parsed.errors) err << "  " << e.ToString() << "\n";
    return kReproduceRefused;
  }
  out << "stored: " << o.path << ", case \"" << parsed.value.name() << "\", seed " << s.seed << ", "
      << s.steps << " steps, " << s.solver_version << ", "
      << (s.build_isa.empty() ? "unrecorded" : s.build_isa) << " build\n";
  if (casespec::CaseSha256(parsed.value) != s.case_sha256) {
    out << "note: the stored case text does not hash to the stored case_sha256 " << s.case_sha256
        << ": the file was changed after it was written\n";
  }
  std::optional<TempFolder> temp;
  std::string rerun = o.out_path;
  if (rerun.empty()) {
    temp.emplace();
    rerun = (temp->path() / "reproduced.h5").string();
  }
  out << "re-run: " << kSolverVersion << ", " << BuildIsa() << " build, " << o.threads
      << " thread(s), into " << rerun << std::endl;
  LocalRunOptions lo;
  lo.case_text = s.case_text;
  lo.case_source = o.path + " (case_textproto)";
  lo.threads = o.threads;
  lo.out_path = rerun;
  lo.progress = o.progress;
  const LocalRunOutcome r = RunLocalCase(lo);
  if (r.exit_code != 0) {
    err << "riser reproduce: the re-run of " << o.path << " did not finish: " << r.message << "\n";
    return r.end == RunEnd::kBadInput ? kReproduceRefused : kReproduceFailed;
  }
  return Verdict(o.path, rerun, out, err);
}

// An ensemble average's members as /members records them.
struct Member {
  std::int64_t run_id = 0;
  std::uint64_t seed = 0;
  std::string case_text;  // the first member's case with this member's seed
  std::string path;       // the re-run's result
};

struct StoredEnsemble {
  std::vector<Member> members;
  std::string case_sha256;  // the ensemble's case
  std::int64_t ensemble_id = 0;
  std::uint32_t sweep_point = 0;
  store::AverageBounds bounds;     // the members' grid
  std::int64_t state_through = 0;  // the last run folded into the stored /state
};

// Reads /members and rebuilds each member's case; returns "" or why the average cannot be
// reproduced from its file (the exit-2 reasons).
std::string ReadEnsemble(const store::H5Reader& r, const std::string& path, StoredEnsemble& e) {
  const auto stored = store::ReadEnsembleMembers(r);
  if (!stored) {
    return path +
           " is an ensemble average without /members (written before riser recorded its "
           "runs' seeds): it does not reproduce from its own file";
  }
  const auto ids = r.ReadVectorInt("/run_ids");
  if (ids.empty()) return path + ": an average of no runs";
  const auto parsed =
      casespec::ParseCaseText(stored->case_textproto, path + " (/members case_textproto)");
  if (!parsed.ok()) return path + ": the members' case text does not parse";
  riser::v1::Case c = parsed.value;
  for (std::size_t k = 0; k < ids.size(); ++k) {
    const store::EnsembleMember& m = stored->members[k];
    const std::string refusal = VersionRefusal(path, m.solver_version, m.build_isa);
    if (!refusal.empty()) return refusal + " (run-" + std::to_string(ids[k]) + ")";
    c.set_seed(m.seed);
    if (casespec::CaseSha256(c) != m.case_sha256) {
      return path + ": run-" + std::to_string(ids[k]) + "'s case_sha256 is not that of the " +
             "members' case with its seed " + std::to_string(m.seed) + ": the file was changed";
    }
    e.members.push_back({ids[k], m.seed, casespec::CanonicalText(c), ""});
  }
  e.case_sha256 = r.ReadStringAttribute("/", "case_sha256");
  e.ensemble_id =
      store::ParseNumberedName(r.ReadStringAttribute("/", "ensemble_id"), store::kEnsemblePrefix)
          .value_or(0);
  e.sweep_point = static_cast<std::uint32_t>(r.ReadIntAttribute("/", "sweep_point"));
  e.bounds.nx = static_cast<std::size_t>(c.grid().nx());
  e.bounds.ny = static_cast<std::size_t>(c.grid().ny());
  if (r.HasAttribute("/", "state_through_run_id")) {
    e.state_through = r.ReadIntAttribute("/", "state_through_run_id");
  }
  return "";
}

// Re-runs every member, `jobs` at a time; returns "" or the first failure.
std::string RunMembers(const ReproduceOptions& o, const fs::path& dir, StoredEnsemble& e) {
  std::atomic<std::size_t> next{0};
  std::mutex mu;
  std::string failure;
  const auto worker = [&] {
    for (std::size_t k = next++; k < e.members.size(); k = next++) {
      Member& m = e.members[k];
      m.path = (dir / ("run-" + std::to_string(m.run_id) + ".h5")).string();
      LocalRunOptions lo;
      lo.case_text = m.case_text;
      lo.case_source = o.path + " (run-" + std::to_string(m.run_id) + ")";
      lo.threads = o.threads;
      lo.out_path = m.path;
      lo.progress = false;
      const LocalRunOutcome r = RunLocalCase(lo);
      if (r.exit_code != 0) {
        std::lock_guard<std::mutex> lock(mu);
        if (failure.empty()) failure = "run-" + std::to_string(m.run_id) + ": " + r.message;
        return;
      }
    }
  };
  std::vector<std::thread> pool;
  for (int j = 0; j < o.jobs; ++j) pool.emplace_back(worker);
  for (auto& t : pool) t.join();
  return failure;
}

int ReproduceEnsemble(const ReproduceOptions& o, const store::H5Reader& r, std::ostream& out,
                      std::ostream& err) {
  StoredEnsemble e;
  std::string why;
  try {
    why = ReadEnsemble(r, o.path, e);
  } catch (const store::H5Error& x) {
    why = o.path + " is not a readable ensemble average: " + x.what();
  }
  if (!why.empty()) {
    err << "riser reproduce: " << why << "\n";
    return kReproduceRefused;
  }
  out << "stored: " << o.path << ", the average of " << e.members.size() << " run(s) of "
      << store::EnsembleName(e.ensemble_id) << " at sweep point " << e.sweep_point << "\n"
      << "re-run: each run on " << o.threads << " thread(s), " << o.jobs << " at a time, "
      << kSolverVersion << ", " << BuildIsa() << " build" << std::endl;
  TempFolder temp;
  const std::string failure = RunMembers(o, temp.path(), e);
  if (!failure.empty()) {
    err << "riser reproduce: a run of " << o.path << " did not finish: " << failure << "\n";
    return kReproduceFailed;
  }
  // The server's update, with the runs it had settled when it wrote the file (those up to
  // state_through_run_id; a later one was still unfinished then), so /state comes out the same.
  store::SweepPointResults runs;
  for (const auto& m : e.members) runs.succeeded.push_back({m.run_id, m.path});
  if (e.state_through < e.members.back().run_id) runs.first_unfinished = e.state_through + 1;
  const std::string average =
      o.out_path.empty() ? (temp.path() / "average.h5").string() : o.out_path;
  try {
    store::UpdateEnsembleAverage(average, runs, e.bounds, e.case_sha256, e.ensemble_id,
                                 e.sweep_point);
  } catch (const store::H5Error& x) {
    err << "riser reproduce: the re-run average of " << o.path << " failed: " << x.what() << "\n";
    return kReproduceFailed;
  }
  return Verdict(o.path, average, out, err);
}

}  // namespace

bool SameBitsAcrossLevels(const std::string& a, const std::string& b) {
  if (a == b) return true;
  return !IsBaseline(a) && !IsBaseline(b);
}

int Reproduce(const ReproduceOptions& o, std::ostream& out, std::ostream& err) {
  if (o.threads < 1 || o.jobs < 1) {
    err << "riser reproduce: --threads = " << o.threads << ", --jobs = " << o.jobs
        << ": both must be >= 1\n";
    return kReproduceRefused;
  }
  std::unique_ptr<store::H5Reader> file;
  try {
    file = std::make_unique<store::H5Reader>(o.path);
  } catch (const store::H5Error&) {
    err << "riser reproduce: " << o.path << ": " << UnreadableReason(o.path) << "\n";
    return kReproduceRefused;
  }
  const store::H5Reader& r = *file;
  Stored s;
  try {
    if (!r.HasAttribute("/", "case_textproto") && r.Exists("/run_ids")) {
      return ReproduceEnsemble(o, r, out, err);
    }
    if (!r.HasAttribute("/", "case_textproto")) {
      err << "riser reproduce: " << o.path
          << " is not a riser result: it has no case_textproto attribute on / (a run's result) "
             "and no /members (an ensemble average)\n";
      return kReproduceRefused;
    }
    s = ReadStored(r);
  } catch (const store::H5Error& e) {
    err << "riser reproduce: " << o.path << " is not a readable riser result: " << e.what() << "\n";
    return kReproduceRefused;
  }
  const std::string refusal = VersionRefusal(o.path, s.solver_version, s.build_isa);
  if (!refusal.empty()) {
    err << "riser reproduce: " << refusal << "\n";
    return kReproduceRefused;
  }
  return ReproduceRun(o, s, out, err);
}

}  // namespace riser::worker
