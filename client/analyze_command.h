// `riser analyze`: the analysis of Sec. 4 of the seed paper (Soong's clusters, Welch PSD,
// Daubechies multi-resolution analysis) on any CSV signal file, measured or simulated.
#pragma once

#include <cstddef>
#include <iosfwd>
#include <string>

namespace riser::client {

struct AnalyzeOptions {
  double rate_hz = 0;                  // --rate: sampling rate of the rows, Hz (required, > 0)
  bool json = false;                   // --json: machine-readable output
  double sigma = 2;                    // --sigma: k of Soong's threshold mean + k sigma
  std::string wavelet = "db4";         // --wavelet: db1..db20
  int levels = 7;                      // --levels: wavelet levels L
  std::string mode = "periodization";  // --mode: PyWavelets boundary mode
  std::size_t segment = 0;             // --segment: Welch segment length in samples; 0 = default
};

// `riser analyze SIGNAL.csv --rate HZ [--json] [--sigma K] [--wavelet db4] [--levels 7]
// [--mode periodization] [--segment N]`: per column, the cluster count, mean duration (Eq. 34),
// time fraction, frequency, mean eps_s in clusters and threshold; the dominant PSD frequency;
// the wavelet cluster frequency and its band. Returns 0, or 2 with a message naming the file,
// line, column or flag at fault.
int RunAnalyze(const std::string& signal_path, const AnalyzeOptions& options, std::ostream& out,
               std::ostream& err);

}  // namespace riser::client
