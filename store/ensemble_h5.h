// The ensemble HDF5 file: the mean profiles of one sweep point of an ensemble, averaged over its
// succeeded runs in run order, with their spread and 95% confidence band per cell.
//
// Layout (every field f of /mean/{eps_s, vp_x, vp_y, ug_x, ug_y, p, ...} (AveragedFields) present
// in all the run files, each an ny x nx matrix or one value per row, as in the run files):
//   /grid/x, /grid/y      cell centres, copied from the first run
//   /mean/f               mean over the runs
//   /std/f                sample standard deviation (divisor n - 1; 0 when n = 1)
//   /ci95_low/f           mean - t(0.975, n - 1) std / sqrt(n) (= mean when n = 1)
//   /ci95_high/f          mean + t(0.975, n - 1) std / sqrt(n)
//   /run_ids              int64 ids of the runs averaged, ascending
//   /state/mean/f, /state/m2/f   Welford's running mean and sum of squared deviations over the
//                         settled runs (below), from which the next update continues
//   root attributes: n (int64), run_ids ("run-3,run-5,..."), case_sha256 (the ensemble's case),
//                    ensemble_id ("ens-N"), sweep_point (int64), state_n (int64, the settled runs
//                    in /state), state_through_run_id (int64)
//   /members/seed         uint64 seed of each run, in the order of /run_ids
//   /members attributes:  case_textproto (the first run's resolved case: the runs of a sweep
//                         point differ in their seed only), and one line per run, in the same
//                         order, of case_sha256, solver_version and build_isa, read from each
//                         run file as it is folded in (a state without them is rebuilt)
// With /members the average reproduces from its own file (`riser reproduce`): each run's case is
// case_textproto with its seed, checked against its case_sha256.
//
// The statistics are Welford's updates (as analysis::Summarize) over the succeeded runs in
// ascending run id, so they depend on the set of runs alone, not on the order of their uploads.
// The runs up to the first unfinished run of the sweep point are settled: no run can join them
// later, so their running sums are kept in /state and folded into once. An update reads the
// state, folds in the newly settled runs and then the succeeded runs beyond the first unfinished
// one (kept out of /state), one run file open at a time; memory is a few arrays per field of the
// grid's size, whatever the number of runs. Without a usable state (no file, an older layout, run
// ids that disagree) the update streams every run file from the first.
//
// The file is derived data: it can always be rebuilt from the run files, so it is written
// atomically (H5Writer's PATH.partial + rename) outside any database transaction.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "store/h5_file.h"
#include "store/queue_db.h"

namespace riser::store {

// The fields averaged, in the order they are written.
const std::vector<std::string>& AveragedFields();

// What the case of a sweep point allows a run file to declare: /grid/x at most nx values, /grid/y
// at most ny, every averaged field at most nx x ny (rank 1 or 2). Checked on the dataspaces
// before any value is read.
struct AverageBounds {
  std::size_t nx = 0;  // grid.nx of the sweep point's case
  std::size_t ny = 0;  // grid.ny
};

// Throws H5Error naming the run, the dataset, its declared size and the bound when a dataset of
// the result file at `path` that the average reads is larger than `bounds` allow.
void CheckResultBounds(const std::string& path, std::int64_t run_id, const AverageBounds& bounds);

// Updates the average file `path` of one sweep point from its runs (as QueueDb::SweepPointResults
// reports them, read in one snapshot). Throws H5Error naming the run and the dataset when a run
// file cannot be read, is larger than `bounds` allow, or its grid or a field's shape differs from
// the first run's.
void UpdateEnsembleAverage(const std::string& path, const SweepPointResults& runs,
                           const AverageBounds& bounds, const std::string& case_sha256,
                           std::int64_t ensemble_id, std::uint32_t sweep_point);

// One run of an average as /members records it: its result file's root attributes.
struct EnsembleMember {
  std::uint64_t seed = 0;
  std::string case_sha256, solver_version, build_isa;
};

struct EnsembleMembers {
  std::string case_textproto;           // the first run's resolved case
  std::vector<EnsembleMember> members;  // in the order of /run_ids
};

// The /members of an average file, one per entry of /run_ids; nullopt for a file without them
// (written before riser recorded them). Throws H5Error when they do not cover /run_ids.
std::optional<EnsembleMembers> ReadEnsembleMembers(const H5Reader& f);

// DATA/ensembles/ens-N/sweep-K.h5
std::string EnsembleAveragePath(const std::string& data_dir, std::int64_t ensemble_id,
                                std::uint32_t sweep_point);

}  // namespace riser::store
