#include "store/ensemble_h5.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>

#include "analysis/statistics.h"
#include "store/h5_file.h"
#include "store/run_ids.h"

namespace riser::store {

const std::vector<std::string>& AveragedFields() {
  static const std::vector<std::string> kFields = {"eps_s",
                                                   "vp_x",
                                                   "vp_y",
                                                   "ug_x",
                                                   "ug_y",
                                                   "p",
                                                   "p_axial",
                                                   "p_axial_weight",
                                                   "drag_y",
                                                   "wall_shear",
                                                   "solids_wall_force"};
  return kFields;
}

std::string EnsembleAveragePath(const std::string& data_dir, std::int64_t ensemble_id,
                                std::uint32_t sweep_point) {
  return data_dir + "/ensembles/ens-" + std::to_string(ensemble_id) + "/sweep-" +
         std::to_string(sweep_point) + ".h5";
}

namespace {

std::string Dims(const std::vector<hsize_t>& shape) {
  std::string s;
  for (std::size_t k = 0; k < shape.size(); ++k) s += (k ? " x " : "") + std::to_string(shape[k]);
  return s.empty() ? "a scalar" : s;
}

// Throws unless dataset `name` of `f` has rank 1 or 2 and at most `limit` values; returns its
// shape. Only the dataspace is read.
std::vector<hsize_t> CheckedShape(const H5Reader& f, std::int64_t run_id, const std::string& name,
                                  std::size_t limit, const std::string& rule) {
  const auto shape = f.Shape(name);
  std::size_t count = 1;
  bool over = shape.empty() || shape.size() > 2;
  for (const hsize_t d : shape) {
    if (d != 0 && count > limit / d) over = true;
    count *= static_cast<std::size_t>(d);
  }
  if (over || count > limit) {
    throw H5Error(RunName(run_id) + ": " + name + " declares " + Dims(shape) + " values: " + rule +
                  " allows at most " + std::to_string(limit) + " (rank 1 or 2); not read");
  }
  return shape;
}

std::string CellRule(const AverageBounds& b) {
  return "the sweep point's case (grid.ny x grid.nx = " + std::to_string(b.ny) + " x " +
         std::to_string(b.nx) + " cells)";
}

// Welford's running mean and sum of squared deviations per cell of one field.
struct FieldSums {
  std::vector<hsize_t> shape;
  std::vector<double> mean, m2;
};

// The running sums over runs folded in ascending run id.
struct Sums {
  std::int64_t n = 0;
  std::vector<std::int64_t> run_ids;
  std::vector<EnsembleMember> members;  // one per run id
  std::string first_case;               // the first run's case_textproto
  bool has_x = false, has_y = false;
  std::vector<double> grid_x, grid_y;
  std::map<std::string, FieldSums> fields;  // the fields present in every run so far
};

// The update of analysis::Summarize, cell by cell: the statistics after n runs are Summarize's over
// the n values in the order folded.
void Fold(FieldSums& s, const std::vector<double>& x, std::int64_t n) {
  const double dn = static_cast<double>(n);
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double delta = x[i] - s.mean[i];
    s.mean[i] += delta / dn;
    s.m2[i] += delta * (x[i] - s.mean[i]);
  }
}

// The grid axis `name` of a run: recorded from the first run, compared with it afterwards.
void FoldAxis(const H5Reader& f, std::int64_t run_id, const char* name, std::size_t limit,
              const AverageBounds& b, bool first, const Sums& s, bool* has,
              std::vector<double>* v) {
  if (first) {
    *has = f.Exists(name);
    if (*has) {
      CheckedShape(f, run_id, name, limit, CellRule(b));
      *v = f.ReadVector(name);
    }
    return;
  }
  if (!*has) return;
  CheckedShape(f, run_id, name, limit, CellRule(b));
  if (f.ReadVector(name) != *v) {
    throw H5Error(RunName(run_id) + ": " + name + " differs from " + RunName(s.run_ids.front()) +
                  "'s: the runs of one sweep point must share the grid");
  }
}

// The run's identity attributes, appended to s.members (and the first run's case text).
void FoldIdentity(const H5Reader& f, std::int64_t run_id, Sums& s) {
  try {
    EnsembleMember m;
    m.seed = f.ReadUint64Attribute("/", "seed");
    m.case_sha256 = f.ReadStringAttribute("/", "case_sha256");
    m.solver_version = f.ReadStringAttribute("/", "solver_version");
    if (f.HasAttribute("/", "build_isa")) m.build_isa = f.ReadStringAttribute("/", "build_isa");
    if (s.n == 0) s.first_case = f.ReadStringAttribute("/", "case_textproto");
    s.members.push_back(std::move(m));
  } catch (const H5Error& e) {
    throw H5Error(RunName(run_id) + ": not a riser result: " + e.what());
  }
}

std::string Joined(const std::vector<EnsembleMember>& members, std::string EnsembleMember::*field) {
  std::string s;
  for (std::size_t k = 0; k < members.size(); ++k) {
    if (k) s += '\n';
    s += members[k].*field;
  }
  return s;
}

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (true) {
    const std::size_t end = text.find('\n', start);
    out.push_back(text.substr(start, end - start));
    if (end == std::string::npos) return out;
    start = end + 1;
  }
}

// The /members of the first n runs of an average file; false when it has none for them.
bool LoadMembers(const H5Reader& f, std::size_t n, Sums* s) {
  if (n == 0) return true;
  const auto m = ReadEnsembleMembers(f);
  if (!m || m->members.size() < n) return false;
  s->first_case = m->case_textproto;
  s->members.assign(m->members.begin(), m->members.begin() + static_cast<std::ptrdiff_t>(n));
  return true;
}

// Folds one run file into `s`: the file is opened, its sizes checked, its fields read one at a
// time, and closed again.
void FoldRun(Sums& s, const ResultFile& run, const AverageBounds& b) {
  std::unique_ptr<H5Reader> file;
  try {
    file = std::make_unique<H5Reader>(run.path);
  } catch (const H5Error& e) {
    throw H5Error(RunName(run.run_id) + ": " + e.what());
  }
  const H5Reader& f = *file;
  const bool first = s.n == 0;
  FoldIdentity(f, run.run_id, s);
  FoldAxis(f, run.run_id, "/grid/x", b.nx, b, first, s, &s.has_x, &s.grid_x);
  FoldAxis(f, run.run_id, "/grid/y", b.ny, b, first, s, &s.has_y, &s.grid_y);
  const std::size_t cells = b.nx * b.ny;
  if (first) {
    for (const auto& name : AveragedFields()) {
      const std::string path = "/mean/" + name;
      if (!f.Exists(path)) continue;
      FieldSums fs;
      fs.shape = CheckedShape(f, run.run_id, path, cells, CellRule(b));
      s.fields[name] = std::move(fs);
    }
  }
  const std::int64_t n = s.n + 1;
  for (auto it = s.fields.begin(); it != s.fields.end();) {
    const std::string path = "/mean/" + it->first;
    if (!f.Exists(path)) {  // averaged only where every run has it
      it = s.fields.erase(it);
      continue;
    }
    if (CheckedShape(f, run.run_id, path, cells, CellRule(b)) != it->second.shape) {
      throw H5Error(RunName(run.run_id) + ": " + path + " has a different shape from " +
                    RunName(first ? run.run_id : s.run_ids.front()) + "'s");
    }
    const std::vector<double> x = f.ReadVector(path);
    if (first) it->second.mean.assign(x.size(), 0.0), it->second.m2.assign(x.size(), 0.0);
    Fold(it->second, x, n);
    ++it;
  }
  s.n = n;
  s.run_ids.push_back(run.run_id);
}

// The running sums of the settled runs stored in `path`, if they are usable: the file has them
// and its first state_n run ids are exactly the succeeded runs up to state_through_run_id.
bool LoadState(const std::string& path, const SweepPointResults& runs, const AverageBounds& b,
               Sums* s, std::int64_t* through) {
  if (!std::filesystem::exists(path)) return false;
  try {
    H5Reader f(path);
    if (!f.HasAttribute("/", "state_n") || !f.HasAttribute("/", "state_through_run_id")) {
      return false;
    }
    const std::int64_t n = f.ReadIntAttribute("/", "state_n");
    *through = f.ReadIntAttribute("/", "state_through_run_id");
    const auto ids = f.ReadVectorInt("/run_ids");
    std::vector<std::int64_t> want;
    for (const auto& r : runs.succeeded) {
      if (r.run_id <= *through) want.push_back(r.run_id);
    }
    if (n < 0 || static_cast<std::size_t>(n) != want.size() || ids.size() < want.size() ||
        !std::equal(want.begin(), want.end(), ids.begin())) {
      return false;
    }
    s->n = n;
    s->run_ids = want;
    if (!LoadMembers(f, static_cast<std::size_t>(n), s)) return false;
    if (n == 0) return true;
    s->has_x = f.Exists("/grid/x");
    s->has_y = f.Exists("/grid/y");
    if (s->has_x) s->grid_x = f.ReadVector("/grid/x");
    if (s->has_y) s->grid_y = f.ReadVector("/grid/y");
    if (!f.Exists("/state/mean")) return true;
    for (const auto& name : f.ListGroup("/state/mean")) {
      FieldSums fs;
      fs.shape = CheckedShape(f, 0, "/state/mean/" + name, b.nx * b.ny, CellRule(b));
      fs.mean = f.ReadVector("/state/mean/" + name);
      fs.m2 = f.ReadVector("/state/m2/" + name);
      if (fs.m2.size() != fs.mean.size()) return false;
      s->fields[name] = std::move(fs);
    }
    return true;
  } catch (const H5Error&) {
    return false;  // unreadable or another layout: rebuilt from the run files
  }
}

std::pair<std::size_t, std::size_t> RowsCols(const FieldSums& f) {
  if (f.shape.size() == 2) return {f.shape[0], f.shape[1]};
  return {1, f.mean.size()};
}

void WriteAverage(const std::string& path, const Sums& all, const Sums& settled,
                  std::int64_t through, const std::string& case_sha256, std::int64_t ensemble_id,
                  std::uint32_t sweep_point) {
  std::filesystem::create_directories(std::filesystem::path(path).parent_path());
  H5Writer w(path);
  if (all.has_x) w.WriteVector("/grid/x", all.grid_x);
  if (all.has_y) w.WriteVector("/grid/y", all.grid_y);
  const auto n = static_cast<std::size_t>(all.n);
  const double t = n >= 2 ? analysis::StudentT975(n - 1) : 0.0;
  for (const auto& name : AveragedFields()) {
    const auto it = all.fields.find(name);
    if (it == all.fields.end()) continue;
    const FieldSums& fs = it->second;
    const std::size_t cells = fs.mean.size();
    std::vector<double> sd(cells, 0.0), lo(fs.mean), hi(fs.mean);
    for (std::size_t i = 0; i < cells && n >= 2; ++i) {  // as analysis::Summarize
      sd[i] = std::sqrt(fs.m2[i] / static_cast<double>(n - 1));
      const double half = t * sd[i] / std::sqrt(static_cast<double>(n));
      lo[i] = fs.mean[i] - half;
      hi[i] = fs.mean[i] + half;
    }
    const auto [rows, cols] = RowsCols(fs);
    w.WriteMatrix("/mean/" + name, rows, cols, fs.mean);
    w.WriteMatrix("/std/" + name, rows, cols, sd);
    w.WriteMatrix("/ci95_low/" + name, rows, cols, lo);
    w.WriteMatrix("/ci95_high/" + name, rows, cols, hi);
  }
  // The state keeps the run files' shapes (rank 1 or 2): the next update compares them.
  for (const auto& [name, fs] : settled.fields) {
    if (fs.shape.size() == 2) {
      w.WriteMatrix("/state/mean/" + name, fs.shape[0], fs.shape[1], fs.mean);
      w.WriteMatrix("/state/m2/" + name, fs.shape[0], fs.shape[1], fs.m2);
    } else {
      w.WriteVector("/state/mean/" + name, fs.mean);
      w.WriteVector("/state/m2/" + name, fs.m2);
    }
  }
  std::string id_list;
  for (const auto id : all.run_ids) {
    if (!id_list.empty()) id_list += ',';
    id_list += RunName(id);
  }
  w.WriteVectorInt("/run_ids", all.run_ids);
  w.SetAttribute("/", "n", all.n);
  w.SetAttribute("/", "run_ids", id_list);
  w.SetAttribute("/", "case_sha256", case_sha256);
  w.SetAttribute("/", "ensemble_id", EnsembleName(ensemble_id));
  w.SetAttribute("/", "sweep_point", static_cast<std::int64_t>(sweep_point));
  w.SetAttribute("/", "state_n", settled.n);
  w.SetAttribute("/", "state_through_run_id", through);
  std::vector<std::uint64_t> seeds;
  for (const auto& m : all.members) seeds.push_back(m.seed);
  w.WriteVectorUint64("/members/seed", seeds);
  w.SetAttribute("/members", "case_textproto", all.first_case);
  w.SetAttribute("/members", "case_sha256", Joined(all.members, &EnsembleMember::case_sha256));
  w.SetAttribute("/members", "solver_version",
                 Joined(all.members, &EnsembleMember::solver_version));
  w.SetAttribute("/members", "build_isa", Joined(all.members, &EnsembleMember::build_isa));
  w.Commit();
}

}  // namespace

std::optional<EnsembleMembers> ReadEnsembleMembers(const H5Reader& f) {
  if (!f.Exists("/members/seed")) return std::nullopt;
  const std::size_t n = f.ReadVectorInt("/run_ids").size();
  const auto seeds = f.ReadVectorUint64("/members/seed");
  const auto hashes = Lines(f.ReadStringAttribute("/members", "case_sha256"));
  const auto versions = Lines(f.ReadStringAttribute("/members", "solver_version"));
  const auto levels = Lines(f.ReadStringAttribute("/members", "build_isa"));
  if (seeds.size() != n || hashes.size() != n || versions.size() != n || levels.size() != n) {
    throw H5Error("/members holds " + std::to_string(seeds.size()) + " seeds and " +
                  std::to_string(hashes.size()) + " case hashes for " + std::to_string(n) +
                  " runs in /run_ids: the file is damaged");
  }
  EnsembleMembers out;
  out.case_textproto = f.ReadStringAttribute("/members", "case_textproto");
  for (std::size_t k = 0; k < n; ++k) {
    out.members.push_back({seeds[k], hashes[k], versions[k], levels[k]});
  }
  return out;
}

void CheckResultBounds(const std::string& path, std::int64_t run_id, const AverageBounds& b) {
  const H5Reader f(path);
  const std::string rule = CellRule(b);
  if (f.Exists("/grid/x")) CheckedShape(f, run_id, "/grid/x", b.nx, rule);
  if (f.Exists("/grid/y")) CheckedShape(f, run_id, "/grid/y", b.ny, rule);
  for (const auto& name : AveragedFields()) {
    if (f.Exists("/mean/" + name)) CheckedShape(f, run_id, "/mean/" + name, b.nx * b.ny, rule);
  }
}

void UpdateEnsembleAverage(const std::string& path, const SweepPointResults& runs,
                           const AverageBounds& bounds, const std::string& case_sha256,
                           std::int64_t ensemble_id, std::uint32_t sweep_point) {
  if (runs.succeeded.empty()) {
    throw H5Error("ensemble average " + path + ": no succeeded run to average");
  }
  Sums settled;
  std::int64_t through = 0;
  if (!LoadState(path, runs, bounds, &settled, &through)) {
    settled = Sums{};
    through = 0;
  }
  // Every run up to the first unfinished one is finished for good: its sums can be kept.
  const std::int64_t settled_to = std::max(
      through, runs.first_unfinished ? runs.first_unfinished - 1 : runs.succeeded.back().run_id);
  for (const auto& r : runs.succeeded) {
    if (r.run_id > through && r.run_id <= settled_to) FoldRun(settled, r, bounds);
  }
  Sums all = settled;
  for (const auto& r : runs.succeeded) {
    if (r.run_id > settled_to) FoldRun(all, r, bounds);
  }
  WriteAverage(path, all, settled, settled_to, case_sha256, ensemble_id, sweep_point);
}

}  // namespace riser::store
