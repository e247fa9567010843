#include "worker/reproduce.h"

#include <hdf5.h>
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <ostream>
#include <stdexcept>
#include <string>
#include <vector>

#include "casespec/case_file.h"
#include "store/h5_compare.h"
#include "store/h5_file.h"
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

// Why the file cannot be opened as HDF5, or "" when it can.
std::string UnreadableReason(const std::string& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return "no such file";
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  const htri_t is_hdf5 = H5Fis_hdf5(path.c_str());
  if (is_hdf5 <= 0) return "not an HDF5 file (no HDF5 signature), so not a riser result";
  const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (f < 0) {
    return "an HDF5 file that does not open: truncated or damaged (" +
           std::to_string(fs::file_size(path, ec)) + " bytes)";
  }
  H5Fclose(f);
  return "";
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
  const std::string unreadable = UnreadableReason(o.path);
  if (!unreadable.empty()) {
    err << "riser reproduce: " << o.path << ": " << unreadable << "\n";
    return kReproduceRefused;
  }
  Stored s;
  try {
    const store::H5Reader r(o.path);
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
