#include "store/ensemble_h5.h"

#include <filesystem>
#include <memory>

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

std::string Joined(const std::vector<std::string>& lines) {
  std::string s;
  for (std::size_t k = 0; k < lines.size(); ++k) s += (k ? "\n" : "") + lines[k];
  return s;
}

// /members: what each averaged run was made from, read from its result one file at a time, so
// the average reproduces from its own file (`riser reproduce`).
void WriteMembers(H5Writer& w, const std::vector<ResultFile>& runs) {
  std::vector<std::uint64_t> seeds;
  std::vector<std::string> hashes, versions, levels;
  std::string first_case;
  for (const auto& run : runs) {
    try {
      const H5Reader r(run.path);
      if (first_case.empty()) first_case = r.ReadStringAttribute("/", "case_textproto");
      seeds.push_back(r.ReadUint64Attribute("/", "seed"));
      hashes.push_back(r.ReadStringAttribute("/", "case_sha256"));
      versions.push_back(r.ReadStringAttribute("/", "solver_version"));
      levels.push_back(r.HasAttribute("/", "build_isa") ? r.ReadStringAttribute("/", "build_isa")
                                                        : std::string());
    } catch (const H5Error& e) {
      throw H5Error(RunName(run.run_id) + ": " + e.what());
    }
  }
  w.WriteVectorUint64("/members/seed", seeds);
  w.SetAttribute("/members", "case_textproto", first_case);
  w.SetAttribute("/members", "case_sha256", Joined(hashes));
  w.SetAttribute("/members", "solver_version", Joined(versions));
  w.SetAttribute("/members", "build_isa", Joined(levels));
}

}  // namespace

void WriteEnsembleAverage(const std::string& path, const std::vector<ResultFile>& runs,
                          const std::string& case_sha256, std::int64_t ensemble_id,
                          std::uint32_t sweep_point) {
  if (runs.empty()) throw H5Error("ensemble average " + path + ": no succeeded run to average");
  std::vector<std::unique_ptr<H5Reader>> files;
  for (const auto& r : runs) {
    try {
      files.push_back(std::make_unique<H5Reader>(r.path));
    } catch (const H5Error& e) {
      throw H5Error(RunName(r.run_id) + ": " + e.what());
    }
  }
  const H5Reader& first = *files.front();
  std::filesystem::create_directories(std::filesystem::path(path).parent_path());
  H5Writer w(path);
  for (const char* axis : {"/grid/x", "/grid/y"}) {
    if (!first.Exists(axis)) continue;
    const auto values = first.ReadVector(axis);
    for (std::size_t k = 1; k < files.size(); ++k) {
      if (files[k]->ReadVector(axis) != values) {
        throw H5Error(RunName(runs[k].run_id) + ": " + axis + " differs from " +
                      RunName(runs[0].run_id) +
                      "'s: the runs of one sweep point must share the grid");
      }
    }
    w.WriteVector(axis, values);
  }
  const std::size_t n = files.size();
  for (const auto& f : AveragedFields()) {
    const std::string name = "/mean/" + f;
    bool everywhere = true;
    for (const auto& file : files) everywhere = everywhere && file->Exists(name);
    if (!everywhere) continue;
    const auto shape = first.Shape(name);
    std::vector<std::vector<double>> data(n);
    for (std::size_t k = 0; k < n; ++k) {
      if (files[k]->Shape(name) != shape) {
        throw H5Error(RunName(runs[k].run_id) + ": " + name + " has a different shape from " +
                      RunName(runs[0].run_id) + "'s");
      }
      data[k] = files[k]->ReadVector(name);
    }
    const std::size_t cells = data[0].size();
    std::vector<double> mean(cells), sd(cells), lo(cells), hi(cells), cell(n);
    for (std::size_t i = 0; i < cells; ++i) {
      for (std::size_t k = 0; k < n; ++k) cell[k] = data[k][i];
      const auto s = analysis::Summarize(cell);
      mean[i] = s.mean;
      sd[i] = s.stddev;
      lo[i] = s.ci95_low();
      hi[i] = s.ci95_high();
    }
    const std::size_t rows = shape.size() == 2 ? shape[0] : 1;
    const std::size_t cols = shape.size() == 2 ? shape[1] : cells;
    w.WriteMatrix("/mean/" + f, rows, cols, mean);
    w.WriteMatrix("/std/" + f, rows, cols, sd);
    w.WriteMatrix("/ci95_low/" + f, rows, cols, lo);
    w.WriteMatrix("/ci95_high/" + f, rows, cols, hi);
  }
  std::vector<std::int64_t> ids;
  std::string id_list;
  for (const auto& r : runs) {
    ids.push_back(r.run_id);
    if (!id_list.empty()) id_list += ',';
    id_list += RunName(r.run_id);
  }
  w.WriteVectorInt("/run_ids", ids);
  w.SetAttribute("/", "n", static_cast<std::int64_t>(n));
  w.SetAttribute("/", "run_ids", id_list);
  w.SetAttribute("/", "case_sha256", case_sha256);
  w.SetAttribute("/", "ensemble_id", EnsembleName(ensemble_id));
  w.SetAttribute("/", "sweep_point", static_cast<std::int64_t>(sweep_point));
  WriteMembers(w, runs);
  w.Commit();
}

}  // namespace riser::store
