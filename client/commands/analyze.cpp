#include "client/commands/analyze.h"
#include "client/json.h"

#include <cmath>
#include <cstdio>
#include <optional>
#include <ostream>
#include <stdexcept>
#include <string>
#include <vector>

#include "analysis/signal_analysis.h"
#include "analysis/signal_csv.h"
#include "client/command.h"
#include "client/command_list.h"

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
  analysis::SignalAnalysis a;
};

std::string OptHz(const std::optional<double>& hz) { return hz ? Num(*hz) + " Hz" : "none"; }

std::string JsonOpt(const std::optional<double>& v) { return v ? JsonNum(*v) : "null"; }

std::string JsonBand(const analysis::FrequencyBand& b) {
  // Appended piecewise, as Band.
  std::string s(1, '[');
  s += JsonNum(b.low_hz);
  s += ", ";
  s += JsonNum(b.high_hz);
  s += ']';
  return s;
}

void PrintText(const std::string& path, const AnalyzeOptions& o, std::size_t n,
               const std::vector<ColumnResult>& cols, std::ostream& out) {
  const auto& sp = cols.front().a.welch.spectrum;
  out << path << ": " << cols.size() << " column(s), " << n << " samples at " << Num(o.rate_hz)
      << " Hz (" << Num(static_cast<double>(n) / o.rate_hz) << " s)\n";
  out << "settings: clusters above mean + " << Num(o.sigma) << " sigma; Welch PSD "
      << sp.segment_length << "-sample Hann segments x " << sp.segments << ", df "
      << Num(sp.resolution_hz) << " Hz; wavelet " << o.wavelet << ", " << o.mode << ", " << o.levels
      << " levels; noise null: " << o.permutations << " permuted copies, seed " << o.null_seed
      << "\n";
  for (const ColumnResult& c : cols) {
    const auto& s = c.a.clusters;
    const auto& nl = c.a.null;
    const bool any = s.count > 0;
    out << "\n[" << c.name << "]" << (c.a.verdict.noise_dominated ? "  NOISE-DOMINATED" : "")
        << "\n";
    out << "  cluster count            " << s.count;
    if (s.edge_clusters_dropped > 0)
      out << " (+" << s.edge_clusters_dropped << " cut by the record's ends, not counted)";
    out << "\n";
    out << "  mean duration (Eq. 34)   " << (any ? Num(s.mean_duration_s) + " s" : "n/a")
        << "   null " << Num(nl.mean_duration_s.mean) << " s\n";
    out << "  time fraction            " << Num(s.time_fraction) << "   null "
        << Num(nl.time_fraction.mean) << "\n";
    out << "  frequency                " << Num(s.frequency_hz) << " Hz   null "
        << Num(nl.frequency_hz.mean) << " +- " << Num(nl.frequency_hz.sd) << " Hz (z "
        << Num(nl.frequency_z, 3) << ")\n";
    out << "  mean eps_s in clusters   " << (any ? Num(s.mean_eps_s_in_cluster) : "n/a") << "\n";
    out << "  threshold                " << Num(s.threshold) << " (mean " << Num(s.mean) << " + "
        << Num(o.sigma) << " x sigma " << Num(s.stddev) << ")\n";
    out << "  noise-dominated          " << (c.a.verdict.noise_dominated ? "yes: " : "no")
        << c.a.verdict.reason << "\n";
    out << "  dominant PSD frequency   " << OptHz(c.a.welch.dominant_hz()) << " (Welch peak "
        << Num(c.a.welch.peak_hz) << " Hz, p " << Num(c.a.welch.p_value, 3) << "); periodogram "
        << OptHz(c.a.periodogram.dominant_hz()) << " (peak " << Num(c.a.periodogram.peak_hz)
        << " Hz, p " << Num(c.a.periodogram.p_value, 3) << ")\n";
    const auto& w = c.a.wavelet;
    if (w.estimate) {
      const auto& e = *w.estimate;
      out << "  wavelet cluster freq.    " << Num(e.frequency_hz) << " Hz (cluster band D"
          << e.level << " " << Band(e.band) << "; " << e.peaks << " peaks of D" << e.level;
      if (e.level < o.levels) out << "+...+D" << o.levels;
      out << " " << Band(e.counted_band) << ")\n";
    } else {
      out << "  wavelet cluster freq.    none: no level exceeds white noise significantly\n";
    }
    out << "  wavelet levels           variance / white noise (p):";
    for (const auto& t : w.levels) {
      out << " D" << t.level << " "
          << Num(t.white_noise_variance > 0 ? t.variance / t.white_noise_variance : 0.0, 3)
          << (t.significant ? "*" : "") << " (" << Num(t.p_value, 2) << ")";
    }
    out << "\n";
  }
  out << "\n* significant (p < 0.01 after the Bonferroni factor); the null model and the tests: "
         "docs/analysis.md\n";
}

void PrintJson(const std::string& path, const AnalyzeOptions& o, std::size_t n,
               const std::vector<ColumnResult>& cols, std::ostream& out) {
  const auto& sp = cols.front().a.welch.spectrum;
  out << "{\"file\": " << JsonString(path) << ", \"rate_hz\": " << JsonNum(o.rate_hz)
      << ", \"samples\": " << n
      << ", \"observation_s\": " << JsonNum(static_cast<double>(n) / o.rate_hz)
      << ", \"sigma\": " << JsonNum(o.sigma) << ", \"wavelet\": " << JsonString(o.wavelet)
      << ", \"mode\": " << JsonString(o.mode) << ", \"levels\": " << o.levels
      << ", \"welch_segment\": " << sp.segment_length << ", \"welch_segments\": " << sp.segments
      << ", \"psd_resolution_hz\": " << JsonNum(sp.resolution_hz)
      << ", \"null_permutations\": " << o.permutations
      << ", \"null_seed\": " << JsonString(std::to_string(o.null_seed)) << ", \"columns\": [";
  for (std::size_t k = 0; k < cols.size(); ++k) {
    const ColumnResult& c = cols[k];
    const auto& s = c.a.clusters;
    const auto& nl = c.a.null;
    const auto& v = c.a.verdict;
    const double nan = std::nan("");
    out << (k ? ", " : "") << "{\"name\": " << JsonString(c.name)
        << ", \"clusters\": {\"count\": " << s.count
        << ", \"mean_duration_s\": " << JsonNum(s.count ? s.mean_duration_s : nan)
        << ", \"time_fraction\": " << JsonNum(s.time_fraction)
        << ", \"frequency_hz\": " << JsonNum(s.frequency_hz)
        << ", \"mean_eps_s_in_cluster\": " << JsonNum(s.count ? s.mean_eps_s_in_cluster : nan)
        << ", \"threshold\": " << JsonNum(s.threshold) << ", \"mean\": " << JsonNum(s.mean)
        << ", \"stddev\": " << JsonNum(s.stddev)
        << ", \"edge_clusters_dropped\": " << s.edge_clusters_dropped
        << ", \"noise_dominated\": " << (v.noise_dominated ? "true" : "false")
        << ", \"noise_reason\": " << JsonString(v.reason)
        << ", \"null_time_fraction\": " << JsonNum(nl.time_fraction.mean)
        << ", \"null_frequency_hz\": " << JsonNum(nl.frequency_hz.mean)
        << ", \"null_frequency_sd_hz\": " << JsonNum(nl.frequency_hz.sd)
        << ", \"null_mean_duration_s\": "
        << JsonNum(nl.mean_duration_s.n ? nl.mean_duration_s.mean : nan)
        << ", \"frequency_z\": " << JsonNum(nl.frequency_z)
        << ", \"null_permutations\": " << nl.permutations
        << ", \"null_seed\": " << JsonString(std::to_string(nl.seed))
        << ", \"dispersion_index\": " << JsonOpt(v.dispersion_index) << "}";
    const auto& w = c.a.welch;
    const auto& pg = c.a.periodogram;
    out << ", \"spectrum\": {\"dominant_hz\": " << JsonOpt(w.dominant_hz())
        << ", \"peak_hz\": " << JsonNum(w.peak_hz) << ", \"peak_p\": " << JsonNum(w.p_value)
        << ", \"white_noise_psd\": " << JsonNum(w.white_noise_psd)
        << ", \"periodogram_dominant_hz\": " << JsonOpt(pg.dominant_hz())
        << ", \"periodogram_peak_hz\": " << JsonNum(pg.peak_hz)
        << ", \"periodogram_peak_p\": " << JsonNum(pg.p_value) << "}";
    const auto& wb = c.a.wavelet;
    out << ", \"wavelet\": {\"cluster_frequency_hz\": "
        << (wb.estimate ? JsonNum(wb.estimate->frequency_hz) : "null")
        << ", \"level\": " << wb.cluster_level
        << ", \"band_hz\": " << (wb.estimate ? JsonBand(wb.estimate->band) : "null")
        << ", \"counted_band_hz\": " << (wb.estimate ? JsonBand(wb.estimate->counted_band) : "null")
        << ", \"significant_band_hz\": "
        << (wb.cluster_level ? JsonBand(wb.significant_band) : "null")
        << ", \"peaks\": " << (wb.estimate ? std::to_string(wb.estimate->peaks) : "null")
        << ", \"levels\": [";
    for (std::size_t j = 0; j < wb.levels.size(); ++j) {
      const auto& t = wb.levels[j];
      out << (j ? ", " : "") << "{\"level\": " << t.level << ", \"band_hz\": " << JsonBand(t.band)
          << ", \"variance\": " << JsonNum(t.variance)
          << ", \"white_noise_variance\": " << JsonNum(t.white_noise_variance)
          << ", \"null_sd\": " << JsonNum(t.null_sd) << ", \"p\": " << JsonNum(t.p_value)
          << ", \"significant\": " << (t.significant ? "true" : "false") << "}";
    }
    out << "]}}";
  }
  out << "]}\n";
}

// Checks every flag in the order of the flag list; false with the first fault written.
bool FlagsOk(const AnalyzeOptions& o, std::ostream& err) {
  if (!(o.rate_hz > 0) || !std::isfinite(o.rate_hz)) {
    err << "--rate " << Num(o.rate_hz) << ": the sampling rate must be a positive number of Hz\n";
    return false;
  }
  if (!(o.sigma >= 0) || !std::isfinite(o.sigma)) {
    err << "--sigma " << Num(o.sigma) << ": the threshold multiplier must be >= 0\n";
    return false;
  }
  if (!analysis::WaveletByName(o.wavelet)) {
    err << "--wavelet " << o.wavelet << ": unknown wavelet (db1..db20 or haar)\n";
    return false;
  }
  if (!analysis::ParseWaveletMode(o.mode)) {
    err << "--mode " << o.mode
        << ": unknown mode (periodization, symmetric, zero, constant, periodic, reflect)\n";
    return false;
  }
  if (o.levels < 1) {
    err << "--levels " << o.levels << ": must be >= 1\n";
    return false;
  }
  if (!(o.max_cluster_hz >= 0) || !std::isfinite(o.max_cluster_hz)) {
    err << "--max-cluster-hz " << Num(o.max_cluster_hz)
        << ": must be >= 0 Hz (0: every wavelet level may be the cluster band)\n";
    return false;
  }
  if (o.permutations == 1) {
    err << "--permutations 1: the null model's spread needs at least 2 copies (0 turns it off)\n";
    return false;
  }
  if (o.segment == 1) {
    err << "--segment 1: a Welch segment needs at least 2 samples\n";
    return false;
  }
  return true;
}

// Reads the CSV into `table`; false with the fault written when it cannot be read, has fewer than
// 2 rows, or is too short for --levels levels of `wavelet`.
bool ReadSignal(const std::string& signal_path, int levels, const analysis::Wavelet& wavelet,
                analysis::SignalTable& table, std::ostream& err) {
  try {
    table = analysis::ReadSignalCsv(signal_path);
  } catch (const analysis::SignalCsvError& e) {
    err << e.what() << "\n";
    return false;
  }
  const std::size_t n = table.rows();
  if (n < 2) {
    err << signal_path << ": " << n << " data row(s); the analysis needs at least 2\n";
    return false;
  }
  const int max_level = analysis::DwtMaxLevel(n, wavelet.length());
  if (levels > max_level) {
    err << "--levels " << levels << ": " << signal_path << " has " << n << " samples, which allow "
        << (max_level > 0 ? "at most " + std::to_string(max_level) : std::string("no"))
        << " level(s) of " << wavelet.name << " (floor(log2(N / " << wavelet.length() - 1
        << ")))\n";
    return false;
  }
  return true;
}

analysis::SignalAnalysisOptions SignalOptions(const AnalyzeOptions& o,
                                              const analysis::Wavelet& wavelet,
                                              analysis::WaveletMode mode) {
  analysis::SignalAnalysisOptions so;
  so.sigma = o.sigma;
  so.welch_segment = o.segment;
  so.mra = {.wavelet = wavelet.name, .levels = o.levels, .mode = mode};
  so.max_cluster_hz = o.max_cluster_hz;
  so.null_permutations = o.permutations;
  so.null_seed = o.null_seed;
  return so;
}

}  // namespace

int RunAnalyze(const std::string& signal_path, const AnalyzeOptions& o, std::ostream& out,
               std::ostream& err) {
  // Flags first: they are cheaper to check than the file.
  if (!FlagsOk(o, err)) return kExitBadInput;
  const auto wavelet = analysis::WaveletByName(o.wavelet);  // FlagsOk checked both names
  const auto mode = analysis::ParseWaveletMode(o.mode);
  analysis::SignalTable table;
  if (!ReadSignal(signal_path, o.levels, *wavelet, table, err)) return kExitBadInput;
  const analysis::SignalAnalysisOptions so = SignalOptions(o, *wavelet, *mode);
  std::vector<ColumnResult> results;
  try {
    for (std::size_t c = 0; c < table.names.size(); ++c) {
      ColumnResult r;
      r.name = table.names[c];
      r.a = analysis::AnalyzeSignal(table.columns[c], o.rate_hz, so);
      results.push_back(std::move(r));
    }
  } catch (const std::invalid_argument& e) {
    err << signal_path << ": " << e.what() << "\n";
    return kExitBadInput;
  }
  if (o.json)
    PrintJson(signal_path, o, table.rows(), results, out);
  else
    PrintText(signal_path, o, table.rows(), results, out);
  return kExitOk;
}

namespace {

class AnalyzeCommand : public Command {
 public:
  void Register(CLI::App& app) override {
    sub_ = app.add_subcommand(
        "analyze", "Cluster statistics, PSD and wavelet analysis of each column of a CSV signal");
    sub_->add_option("SIGNAL", signal_path_,
                     "CSV file: a header line of names, one column per probe")
        ->required();
    sub_->add_option("--rate", o_.rate_hz, "sampling rate of the rows, Hz")->required();
    sub_->add_flag("--json", o_.json, "machine-readable output");
    sub_->add_option("--sigma", o_.sigma, "cluster threshold: mean + K sigma (default 2)");
    sub_->add_option("--wavelet", o_.wavelet, "Daubechies wavelet db1..db20 (default db4)");
    sub_->add_option("--levels", o_.levels, "wavelet levels (default 7)");
    sub_->add_option("--mode", o_.mode,
                     "wavelet boundary mode as PyWavelets' (default periodization)");
    sub_->add_option("--segment", o_.segment,
                     "Welch segment length in samples (default 2 floor(N/9): 8 segments)");
    sub_->add_option("--permutations", o_.permutations,
                     "permuted copies of the noise null model (default 200)");
    sub_->add_option("--null-seed", o_.null_seed, "seed of the permutations (default 1853189228)");
    sub_->add_option("--max-cluster-hz", o_.max_cluster_hz,
                     "only wavelet levels whose band starts below this; 0 (default): no cap");
  }
  int Run(std::ostream& out, std::ostream& err) override {
    return RunAnalyze(signal_path_, o_, out, err);
  }

 private:
  std::string signal_path_;
  AnalyzeOptions o_;
};

}  // namespace

std::unique_ptr<Command> NewAnalyzeCommand() { return std::make_unique<AnalyzeCommand>(); }

}  // namespace riser::client
