// The ensemble HDF5 file: the mean profiles of one sweep point of an ensemble, averaged over its
// succeeded runs, with their spread and 95% confidence band per cell.
//
// Layout (every field f of /mean/{eps_s, vp_x, vp_y, ug_x, ug_y, p} present in all the run files,
// each an ny x nx matrix as in the run files):
//   /grid/x, /grid/y      cell centres, copied from the first run
//   /mean/f               mean over the runs
//   /std/f                sample standard deviation (divisor n - 1; 0 when n = 1)
//   /ci95_low/f           mean - t(0.975, n - 1) std / sqrt(n) (= mean when n = 1)
//   /ci95_high/f          mean + t(0.975, n - 1) std / sqrt(n)
//   /run_ids              int64 ids of the runs averaged, ascending
//   root attributes: n (int64), run_ids ("run-3,run-5,..."), case_sha256 (the ensemble's case),
//                    ensemble_id ("ens-N"), sweep_point (int64)
//   /members/seed         uint64 seed of each run, in the order of /run_ids
//   /members attributes:  case_textproto (the first run's resolved case: the runs of a sweep
//                         point differ in their seed only), and one line per run, in the same
//                         order, of case_sha256, solver_version and build_isa
// With /members the average reproduces from its own file (`riser reproduce`): each run's case is
// case_textproto with its seed, checked against its case_sha256.
// The file is derived data: it can always be rebuilt from the run files, so it is written
// atomically (H5Writer's PATH.partial + rename) outside any database transaction.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "store/queue_db.h"

namespace riser::store {

// The fields averaged, in the order they are written.
const std::vector<std::string>& AveragedFields();

// Averages the run files (in the order given) into `path`. Throws H5Error naming the run and the
// dataset when a run file cannot be read or its grid or a field's shape differs from the first's.
void WriteEnsembleAverage(const std::string& path, const std::vector<ResultFile>& runs,
                          const std::string& case_sha256, std::int64_t ensemble_id,
                          std::uint32_t sweep_point);

// DATA/ensembles/ens-N/sweep-K.h5
std::string EnsembleAveragePath(const std::string& data_dir, std::int64_t ensemble_id,
                                std::uint32_t sweep_point);

}  // namespace riser::store
