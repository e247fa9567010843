// `riser analyze` end to end on small CSV files: numbers in the text and JSON output, exit codes,
// and messages that name the file, line, column or flag at fault.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <random>
#include <sstream>
#include <string>

#include "client/command.h"
#include "client/commands/analyze.h"

namespace riser::client {
namespace {

namespace fs = std::filesystem;

// A per-process scratch directory, removed when the test program exits.
fs::path TempDir() {
  struct Dir {
    fs::path path = fs::temp_directory_path() / ("riser_analyze_" + std::to_string(::getpid()));
    Dir() { fs::create_directories(path); }
    ~Dir() {
      std::error_code ec;
      fs::remove_all(path, ec);
    }
  };
  static const Dir dir;
  return dir.path;
}

fs::path WriteFile(const std::string& name, const std::string& text) {
  const fs::path p = TempDir() / name;
  std::ofstream(p) << text;
  return p;
}

// 1000 rows at 100 Hz. "centre": five 20-sample pulses of 1 on zeros (as in
// AnalysisClusters.RectangularPulsesGiveExactCountDurationsAndTimeFraction: threshold
// 0.1 + 2 sqrt(90/999) = 0.7003002, duration (21 - 2 thr) / 100 = 0.195994 s, time fraction
// 0.097997, 0.5 Hz, mean eps_s in clusters 1). "wall": 0.05 + 0.01 sin(2 pi 2.5 t), which never
// exceeds mean + 2 sigma (a sine peaks at sqrt(2) sigma), so no clusters; its PSD peaks at 2.5 Hz.
std::string PulseCsv() {
  std::ostringstream s;
  s << "centre, wall\n";
  for (int i = 0; i < 1000; ++i) {
    const bool in = i % 200 >= 100 && i % 200 < 120;
    s << (in ? 1 : 0) << ", " << 0.05 + 0.01 * std::sin(2 * std::numbers::pi * 2.5 * i / 100.0)
      << "\n";
  }
  return s.str();
}

const double kThr = 0.1 + 2 * std::sqrt(90.0 / 999.0);
const double kTau = (21 - 2 * kThr) / 100;

// The number after "key": at or after position `from` of a JSON text; NaN if absent.
double JsonValue(const std::string& json, const std::string& key, std::size_t from = 0) {
  const auto p = json.find("\"" + key + "\": ", from);
  if (p == std::string::npos) return std::nan("");
  return std::strtod(json.c_str() + p + key.size() + 4, nullptr);
}

TEST(AnalysisCli, TextOutputListsClusterSpectrumAndWaveletNumbers) {
  const fs::path csv = WriteFile("pulses.csv", PulseCsv());
  std::ostringstream out, err;
  ASSERT_EQ(RunAnalyze(csv.string(), {.rate_hz = 100}, out, err), kExitOk) << err.str();
  const std::string t = out.str();
  EXPECT_TRUE(err.str().empty()) << err.str();
  EXPECT_NE(t.find("2 column(s), 1000 samples at 100 Hz (10 s)"), std::string::npos) << t;
  EXPECT_NE(t.find("[centre]\n  cluster count            5\n"), std::string::npos) << t;
  EXPECT_NE(t.find("mean duration (Eq. 34)   0.195994 s"), std::string::npos) << t;
  EXPECT_NE(t.find("time fraction            0.097997   null "), std::string::npos) << t;
  EXPECT_NE(t.find("frequency                0.5 Hz"), std::string::npos) << t;
  EXPECT_NE(t.find("mean eps_s in clusters   1\n"), std::string::npos) << t;
  EXPECT_NE(t.find("threshold                0.7003 (mean 0.1 + 2 x sigma 0.30015)"),
            std::string::npos)
      << t;
  // The centre's clusters last 20 samples: the permuted copies cross the threshold 18 times as
  // often, so the centre is not noise. The wall's sine never crosses mean + 2 sigma (its peak is
  // sqrt(2) sigma): no clusters in it or its copies, reported as such.
  EXPECT_NE(t.find("noise-dominated          no\n"), std::string::npos) << t;
  EXPECT_NE(t.find("[wall]  NOISE-DOMINATED\n  cluster count            0\n  mean duration (Eq. 34)"
                   "   n/a"),
            std::string::npos)
      << t;
  EXPECT_NE(
      t.find("noise-dominated          yes: no clusters in the signal or its permuted copies"),
      std::string::npos)
      << t;
  // Welch default: 2 floor(1000 / 9) = 222 samples, df = 100 / 222 = 0.45 Hz; 2.5 Hz lies
  // between bins 5 (2.252 Hz) and 6 (2.703 Hz), nearer to 6.
  EXPECT_NE(t.find("dominant PSD frequency   2.7027 Hz"), std::string::npos) << t;
  EXPECT_NE(t.find("wavelet cluster freq.    0.5 Hz (cluster band D"), std::string::npos) << t;
}

// The permutations' seed is 64-bit unsigned: JSON carries it as the decimal string protobuf's JSON
// uses for 64-bit integers (a JSON number above 2^53 loses digits in most parsers).
TEST(AnalysisCli, JsonCarriesTheNullSeedExactlyAsAString) {
  const fs::path csv = WriteFile("pulses.csv", PulseCsv());
  std::ostringstream out, err;
  AnalyzeOptions o;
  o.rate_hz = 100;
  o.json = true;
  o.null_seed = ~std::uint64_t{0};
  ASSERT_EQ(RunAnalyze(csv.string(), o, out, err), kExitOk) << err.str();
  const std::string j = out.str();
  EXPECT_NE(j.find("\"null_seed\": \"18446744073709551615\", \"columns\""), std::string::npos);
  EXPECT_NE(j.find("\"null_seed\": \"18446744073709551615\", \"dispersion_index\""),
            std::string::npos)
      << j;
}

TEST(AnalysisCli, JsonCarriesTheSameNumbers) {
  const fs::path csv = WriteFile("pulses.csv", PulseCsv());
  std::ostringstream out, err;
  ASSERT_EQ(RunAnalyze(csv.string(), {.rate_hz = 100, .json = true}, out, err), kExitOk)
      << err.str();
  const std::string j = out.str();
  EXPECT_EQ(j.front(), '{');
  EXPECT_EQ(j.substr(j.size() - 3), "]}\n");
  EXPECT_EQ(JsonValue(j, "samples"), 1000);
  EXPECT_EQ(JsonValue(j, "levels"), 7);
  EXPECT_NE(j.find("\"mode\": \"periodization\""), std::string::npos);
  const auto centre = j.find("\"name\": \"centre\"");
  const auto wall = j.find("\"name\": \"wall\"");
  ASSERT_NE(centre, std::string::npos);
  ASSERT_NE(wall, std::string::npos);
  EXPECT_EQ(JsonValue(j, "count", centre), 5);
  EXPECT_NEAR(JsonValue(j, "mean_duration_s", centre), kTau, 1e-11);
  EXPECT_NEAR(JsonValue(j, "time_fraction", centre), 5 * kTau / 10, 1e-11);
  EXPECT_NEAR(JsonValue(j, "frequency_hz", centre), 0.5, 1e-12);
  EXPECT_NEAR(JsonValue(j, "threshold", centre), kThr, 1e-11);
  EXPECT_EQ(JsonValue(j, "mean_eps_s_in_cluster", centre), 1);
  EXPECT_EQ(JsonValue(j, "count", wall), 0);
  EXPECT_NE(j.find("\"mean_duration_s\": null", wall), std::string::npos) << j;
  EXPECT_NEAR(JsonValue(j, "dominant_hz", wall), 600.0 / 222, 1e-9);
  EXPECT_FALSE(std::isnan(JsonValue(j, "cluster_frequency_hz", wall)));
  // The wavelet estimate counts the five sharp pulses once each (see
  // AnalysisWavelet.ClusterFrequencyCountsSharpClustersOnce): 5 / 10 s.
  EXPECT_NEAR(JsonValue(j, "cluster_frequency_hz", centre), 0.5, 1e-12);
  // The noise null model beside the statistics.
  EXPECT_NE(j.find("\"noise_dominated\": false", centre), std::string::npos) << j;
  EXPECT_LT(j.find("\"noise_dominated\": false", centre), wall);
  EXPECT_NE(j.find("\"noise_dominated\": true", wall), std::string::npos) << j;
  EXPECT_GT(JsonValue(j, "null_frequency_hz", centre), 5.0);  // the copies' crossings
  EXPECT_LT(JsonValue(j, "frequency_z", centre), -3.0);
  EXPECT_EQ(JsonValue(j, "null_permutations", centre), 200);
  EXPECT_NE(j.find("\"dispersion_index\": null", centre), std::string::npos) << j;
  EXPECT_NE(j.find("\"white_noise_variance\": ", centre), std::string::npos) << j;
}

TEST(AnalysisCli, WhiteNoiseCsvIsNoiseWithNoBandAndNoDominantFrequency) {
  // 1331 samples (10 s at 133.12 Hz) of Gaussian noise. Soong's criterion still finds about
  // N p (1 - p) = 30 "clusters" (p = 0.0228 above mean + 2 sigma), at about 3 Hz; the permuted
  // copies find the same, so the column is noise-dominated, and neither the spectrum nor the
  // wavelet levels stand out from white noise.
  std::mt19937_64 gen(2026);
  std::normal_distribution<double> normal(0.01, 0.002);
  std::string text = "noise\n";
  for (int i = 0; i < 1331; ++i) text += std::to_string(normal(gen)) + "\n";
  const fs::path csv = WriteFile("noise.csv", text);
  std::ostringstream out, err;
  ASSERT_EQ(RunAnalyze(csv.string(), {.rate_hz = 133.12, .json = true}, out, err), kExitOk)
      << err.str();
  const std::string j = out.str();
  EXPECT_GT(JsonValue(j, "count"), 10);
  EXPECT_NE(j.find("\"noise_dominated\": true"), std::string::npos) << j;
  EXPECT_NE(j.find("\"dominant_hz\": null"), std::string::npos) << j;
  EXPECT_NE(j.find("\"cluster_frequency_hz\": null"), std::string::npos) << j;
  EXPECT_NE(j.find("\"level\": 0,"), std::string::npos) << j;
}

TEST(AnalysisCli, SigmaFlagChangesTheThreshold) {
  // k = 1: threshold 0.1 + sqrt(90/999) = 0.40015; duration (21 - 2 * 0.40015) / 100 = 0.2019970.
  const fs::path csv = WriteFile("pulses.csv", PulseCsv());
  std::ostringstream out, err;
  ASSERT_EQ(RunAnalyze(csv.string(), {.rate_hz = 100, .json = true, .sigma = 1}, out, err),
            kExitOk);
  EXPECT_NEAR(JsonValue(out.str(), "mean_duration_s"),
              (21 - 2 * (0.1 + std::sqrt(90.0 / 999.0))) / 100, 1e-11);
}

TEST(AnalysisCli, BadInputExits2NamingFileLineColumnOrFlag) {
  struct Case {
    std::string csv_text;  // empty: use the pulse file
    AnalyzeOptions opts;
    std::string expected;  // in stderr, after the path for file errors
  };
  const fs::path good = WriteFile("good.csv", PulseCsv());
  const Case cases[] = {
      {"a,b\n1,2\n3\n", {.rate_hz = 10}, ":3: row has 1 field(s), the header has 2"},
      {"a,b\n1,2\n3,x\n", {.rate_hz = 10}, ":3:2: bad number 'x' in column 'b'"},
      {"", {.rate_hz = 10}, ": empty file"},
      {"a\n1\n", {.rate_hz = 10}, ": 1 data row(s); the analysis needs at least 2"},
      {{}, {.rate_hz = 0}, "--rate 0: the sampling rate must be a positive number of Hz"},
      {{}, {.rate_hz = 100, .sigma = -1}, "--sigma -1"},
      {{}, {.rate_hz = 100, .wavelet = "db99"}, "--wavelet db99: unknown wavelet"},
      {{}, {.rate_hz = 100, .mode = "smooth"}, "--mode smooth: unknown mode"},
      {{},
       {.rate_hz = 100, .levels = 8},
       "--levels 8: " + good.string() +
           " has 1000 samples, which allow at most 7 level(s) "
           "of db4"},
      {{}, {.rate_hz = 100, .segment = 1}, "--segment 1"},
      {{}, {.rate_hz = 100, .permutations = 1}, "--permutations 1: the null model's spread"},
      {{}, {.rate_hz = 100, .max_cluster_hz = -1}, "--max-cluster-hz -1: must be >= 0 Hz"},
  };
  int k = 0;
  for (const Case& c : cases) {
    const fs::path p = c.csv_text.empty() && c.expected.rfind("--", 0) == 0
                           ? good
                           : WriteFile("bad" + std::to_string(k++) + ".csv", c.csv_text);
    std::ostringstream out, err;
    EXPECT_EQ(RunAnalyze(p.string(), c.opts, out, err), kExitBadInput) << c.expected;
    EXPECT_NE(err.str().find(c.expected), std::string::npos) << err.str();
    if (c.expected.rfind("--", 0) != 0) {
      EXPECT_EQ(err.str().rfind(p.string(), 0), 0u) << "names the file: " << err.str();
    }
    EXPECT_TRUE(out.str().empty());
  }
  std::ostringstream out, err;
  EXPECT_EQ(RunAnalyze("/no/such/signal.csv", {.rate_hz = 10}, out, err), kExitBadInput);
  EXPECT_NE(err.str().find("/no/such/signal.csv: cannot open the file"), std::string::npos);
}

TEST(AnalysisCli, RiserBinaryParsesTheFlags) {
  // The real executable: flags reach RunAnalyze, exit codes reach the shell.
  const fs::path csv = WriteFile("pulses.csv", PulseCsv());
  const fs::path out = TempDir() / "out.json";
  const std::string bin = RISER_CLI_PATH;
  const std::string ok = bin + " analyze " + csv.string() +
                         " --rate 100 --json --sigma 2 --wavelet db4 --levels 7 > " + out.string();
  ASSERT_EQ(std::system(ok.c_str()), 0) << ok;
  std::ifstream in(out);
  const std::string j((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(JsonValue(j, "count"), 5) << j;
  const std::string missing_rate = bin + " analyze " + csv.string() + " 2>/dev/null";
  const int rc = std::system(missing_rate.c_str());
  EXPECT_TRUE(WIFEXITED(rc) && WEXITSTATUS(rc) == kExitBadInput) << rc;
  const std::string bad_levels = bin + " analyze " + csv.string() + " --rate 100 --levels 9 2>" +
                                 (TempDir() / "err.txt").string();
  const int rc2 = std::system(bad_levels.c_str());
  EXPECT_TRUE(WIFEXITED(rc2) && WEXITSTATUS(rc2) == kExitBadInput) << rc2;
}

}  // namespace
}  // namespace riser::client
