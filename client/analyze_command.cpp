#include "client/analyze_command.h"
#include "client/json.h"

#include <cmath>
#include <cstdio>
#include <ostream>
#include <stdexcept>
#include <string>
#include <vector>

#include "analysis/clusters.h"
#include "analysis/signal_csv.h"
#include "analysis/spectrum.h"
#include "analysis/wavelet.h"
#include "client/commands.h"

namespace riser::client {
namespace {

// %.6g for people; the JSON carries 12 significant digits.
std::string Num(double v, int digits = 6) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

std::string JsonNum(double v) { return std::isfinite(v) ? Num(v, 12) : "null"; }

std::string Band(const analysis::FrequencyBand& b) {
  // Appended piecewise: GCC 12 gives a false -Wrestrict for "[" + std::string.
  std::string s(1, '[');
  s += Num(b.low_hz);
  s += ", ";
  s += Num(b.high_hz);
  s += "] Hz";
  return s;
}

// Everything computed for one column.
struct ColumnResult {
  std::string name;
  analysis::ClusterStats clusters;
  analysis::Spectrum spectrum;
  analysis::WaveletClusterEstimate wavelet;
};

void PrintText(const std::string& path, const AnalyzeOptions& o, std::size_t n,
               const std::vector<ColumnResult>& cols, std::ostream& out) {
  const auto& sp = cols.front().spectrum;
  out << path << ": " << cols.size() << " column(s), " << n << " samples at " << Num(o.rate_hz)
      << " Hz (" << Num(static_cast<double>(n) / o.rate_hz) << " s)\n";
  out << "settings: clusters above mean + " << Num(o.sigma) << " sigma; Welch PSD "
      << sp.segment_length << "-sample Hann segments x " << sp.segments << ", df "
      << Num(sp.resolution_hz) << " Hz; wavelet " << o.wavelet << ", " << o.mode << ", " << o.levels
      << " levels\n";
  for (const ColumnResult& c : cols) {
    const auto& s = c.clusters;
    const bool any = s.count > 0;
    out << "\n[" << c.name << "]\n";
    out << "  cluster count            " << s.count;
    if (s.edge_clusters_dropped > 0)
      out << " (+" << s.edge_clusters_dropped << " cut by the record's ends, not counted)";
    out << "\n";
    out << "  mean duration (Eq. 34)   " << (any ? Num(s.mean_duration_s) + " s" : "n/a") << "\n";
    out << "  time fraction            " << Num(s.time_fraction) << "\n";
    out << "  frequency                " << Num(s.frequency_hz) << " Hz\n";
    out << "  mean eps_s in clusters   " << (any ? Num(s.mean_eps_s_in_cluster) : "n/a") << "\n";
    out << "  threshold                " << Num(s.threshold) << " (mean " << Num(s.mean) << " + "
        << Num(o.sigma) << " x sigma " << Num(s.stddev) << ")\n";
    out << "  dominant PSD frequency   " << Num(c.spectrum.dominant_hz) << " Hz\n";
    const auto& w = c.wavelet;
    out << "  wavelet cluster freq.    " << Num(w.frequency_hz) << " Hz (cluster band D" << w.level
        << " " << Band(w.band) << "; " << w.peaks << " peaks of D" << w.level;
    if (w.level < o.levels) out << "+...+D" << o.levels;
    out << " " << Band(w.counted_band) << ")\n";
  }
}

void PrintJson(const std::string& path, const AnalyzeOptions& o, std::size_t n,
               const std::vector<ColumnResult>& cols, std::ostream& out) {
  const auto& sp = cols.front().spectrum;
  out << "{\"file\": " << JsonString(path) << ", \"rate_hz\": " << JsonNum(o.rate_hz)
      << ", \"samples\": " << n
      << ", \"observation_s\": " << JsonNum(static_cast<double>(n) / o.rate_hz)
      << ", \"sigma\": " << JsonNum(o.sigma) << ", \"wavelet\": " << JsonString(o.wavelet)
      << ", \"mode\": " << JsonString(o.mode) << ", \"levels\": " << o.levels
      << ", \"welch_segment\": " << sp.segment_length << ", \"welch_segments\": " << sp.segments
      << ", \"psd_resolution_hz\": " << JsonNum(sp.resolution_hz) << ", \"columns\": [";
  for (std::size_t k = 0; k < cols.size(); ++k) {
    const ColumnResult& c = cols[k];
    const auto& s = c.clusters;
    const double nan = std::nan("");
    out << (k ? ", " : "") << "{\"name\": " << JsonString(c.name)
        << ", \"clusters\": {\"count\": " << s.count
        << ", \"mean_duration_s\": " << JsonNum(s.count ? s.mean_duration_s : nan)
        << ", \"time_fraction\": " << JsonNum(s.time_fraction)
        << ", \"frequency_hz\": " << JsonNum(s.frequency_hz)
        << ", \"mean_eps_s_in_cluster\": " << JsonNum(s.count ? s.mean_eps_s_in_cluster : nan)
        << ", \"threshold\": " << JsonNum(s.threshold) << ", \"mean\": " << JsonNum(s.mean)
        << ", \"stddev\": " << JsonNum(s.stddev)
        << ", \"edge_clusters_dropped\": " << s.edge_clusters_dropped << "}"
        << ", \"spectrum\": {\"dominant_hz\": " << JsonNum(c.spectrum.dominant_hz) << "}"
        << ", \"wavelet\": {\"cluster_frequency_hz\": " << JsonNum(c.wavelet.frequency_hz)
        << ", \"level\": " << c.wavelet.level << ", \"band_hz\": ["
        << JsonNum(c.wavelet.band.low_hz) << ", " << JsonNum(c.wavelet.band.high_hz)
        << "], \"counted_band_hz\": [" << JsonNum(c.wavelet.counted_band.low_hz) << ", "
        << JsonNum(c.wavelet.counted_band.high_hz) << "], \"peaks\": " << c.wavelet.peaks << "}}";
  }
  out << "]}\n";
}

}  // namespace

int RunAnalyze(const std::string& signal_path, const AnalyzeOptions& o, std::ostream& out,
               std::ostream& err) {
  // Flags first: they are cheaper to check than the file.
  if (!(o.rate_hz > 0) || !std::isfinite(o.rate_hz)) {
    err << "--rate " << Num(o.rate_hz) << ": the sampling rate must be a positive number of Hz\n";
    return kExitBadInput;
  }
  if (!(o.sigma >= 0) || !std::isfinite(o.sigma)) {
    err << "--sigma " << Num(o.sigma) << ": the threshold multiplier must be >= 0\n";
    return kExitBadInput;
  }
  const auto wavelet = analysis::WaveletByName(o.wavelet);
  if (!wavelet) {
    err << "--wavelet " << o.wavelet << ": unknown wavelet (db1..db20 or haar)\n";
    return kExitBadInput;
  }
  const auto mode = analysis::ParseWaveletMode(o.mode);
  if (!mode) {
    err << "--mode " << o.mode
        << ": unknown mode (periodization, symmetric, zero, constant, periodic, reflect)\n";
    return kExitBadInput;
  }
  if (o.levels < 1) {
    err << "--levels " << o.levels << ": must be >= 1\n";
    return kExitBadInput;
  }
  if (o.segment == 1) {
    err << "--segment 1: a Welch segment needs at least 2 samples\n";
    return kExitBadInput;
  }

  analysis::SignalTable table;
  try {
    table = analysis::ReadSignalCsv(signal_path);
  } catch (const analysis::SignalCsvError& e) {
    err << e.what() << "\n";
    return kExitBadInput;
  }
  const std::size_t n = table.rows();
  if (n < 2) {
    err << signal_path << ": " << n << " data row(s); the analysis needs at least 2\n";
    return kExitBadInput;
  }
  const int max_level = analysis::DwtMaxLevel(n, wavelet->length());
  if (o.levels > max_level) {
    err << "--levels " << o.levels << ": " << signal_path << " has " << n
        << " samples, which allow "
        << (max_level > 0 ? "at most " + std::to_string(max_level) : std::string("no"))
        << " level(s) of " << wavelet->name << " (floor(log2(N / " << wavelet->length() - 1
        << ")))\n";
    return kExitBadInput;
  }

  std::vector<ColumnResult> results;
  try {
    for (std::size_t c = 0; c < table.names.size(); ++c) {
      ColumnResult r;
      r.name = table.names[c];
      const std::vector<double>& x = table.columns[c];
      r.clusters = analysis::DetectClusters(x, o.rate_hz, o.sigma);
      r.spectrum = analysis::WelchPsd(x, o.rate_hz, {.segment_length = o.segment});
      const analysis::Mra mra = analysis::MultiResolution(
          x, o.rate_hz, {.wavelet = wavelet->name, .levels = o.levels, .mode = *mode});
      r.wavelet = analysis::WaveletClusterFrequency(mra, o.rate_hz);
      results.push_back(std::move(r));
    }
  } catch (const std::invalid_argument& e) {
    err << signal_path << ": " << e.what() << "\n";
    return kExitBadInput;
  }
  if (o.json)
    PrintJson(signal_path, o, n, results, out);
  else
    PrintText(signal_path, o, n, results, out);
  return kExitOk;
}

}  // namespace riser::client
