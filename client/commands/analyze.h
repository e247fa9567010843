// `riser analyze`: the analysis of Sec. 4 of the seed paper (Soong's clusters, Welch PSD,
// Daubechies multi-resolution analysis) on any CSV signal file, measured or simulated.
#pragma once

#include <cstddef>
#include <cstdint>
#include <iosfwd>
#include <string>

#include "analysis/noise_null.h"

namespace riser::client {

struct AnalyzeOptions {
  double rate_hz = 0;                  // --rate: sampling rate of the rows, Hz (required, > 0)
  bool json = false;                   // --json: machine-readable output
  double sigma = 2;                    // --sigma: k of Soong's threshold mean + k sigma
  std::string wavelet = "db4";         // --wavelet: db1..db20
  int levels = 7;                      // --levels: wavelet levels L
  std::string mode = "periodization";  // --mode: PyWavelets boundary mode
  std::size_t segment = 0;             // --segment: Welch segment length in samples; 0 = default
  std::size_t permutations = 200;      // --permutations: copies of the noise null model
  std::uint64_t null_seed = analysis::kDefaultNullSeed;  // --null-seed: the permutations' seed
  double max_cluster_hz = 0;  // --max-cluster-hz: cap of the wavelet cluster band; 0 none
};

// `riser analyze SIGNAL.csv --rate HZ [--json] [--sigma K] [--wavelet db4] [--levels 7]
// [--mode periodization] [--segment N] [--permutations M] [--null-seed S] [--max-cluster-hz F]`:
// per column (analysis/signal_analysis.h), the cluster count, mean duration (Eq. 34), time
// fraction, frequency, mean eps_s in clusters and threshold beside the same statistics of the
// noise null model and the noise_dominated verdict; the dominant frequency of the Welch PSD and
// of the whole-record periodogram where significant; every wavelet level's variance against white
// noise and the cluster band (or none) with its cluster frequency. A measured record carries no
// parcel counts, so only the temporal test decides noise_dominated here. Returns 0, or 2 with a
// message naming the file, line, column or flag at fault.
int RunAnalyze(const std::string& signal_path, const AnalyzeOptions& options, std::ostream& out,
               std::ostream& err);

}  // namespace riser::client
