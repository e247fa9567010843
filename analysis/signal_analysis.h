// The whole analysis of one probe signal (Sec. 4 of the seed paper), with the evidence that what
// it reports is not noise: Soong's cluster statistics beside the same statistics of the noise null
// model (noise_null.h), the dominant frequency of the Welch PSD and of the whole-record
// periodogram only where the peak stands significantly above white noise of the same variance,
// and the wavelet cluster band only at levels whose variance significantly exceeds what white
// noise of the same variance puts there. `riser analyze` and the worker's result writer both call
// AnalyzeSignal, so a measured record and a simulated one go through the same code.
//
// The tests (docs/analysis.md, "Noise null model"):
//  - Temporal structure of the clusters: the signal's cluster frequency lies more than
//    cluster_z = 3 standard deviations below the mean over the permuted copies (clusters that
//    last several samples merge the threshold crossings that the same values, in random order,
//    would make). The time fraction cannot tell: a permuted copy has the same samples above the
//    threshold.
//  - Counting noise (only where the caller knows the signal's Poisson floor, as the solver does
//    from the parcels in the probe window): the signal is noise-dominated when its variance is
//    less than counting_noise_factor = 2 times the floor, i.e. when independent parcels would
//    account for at least half of it (Campbell's theorem; clustering adds variance above it).
//  - noise_dominated = no temporal structure, or counting noise.
//  - Wavelet levels: each level's energy is compared with the copies' by a scaled chi-square fit
//    to their mean and variance; a level is significant when its Bonferroni-adjusted upper-tail
//    probability (times the number of levels) is below alpha = 0.01.
//  - Spectral peak: the largest non-DC bin against a scaled chi-square fit to every bin from 2
//    up of every copy's spectrum; significant when its Sidak-adjusted probability over the bins
//    searched, 1 - (1 - p)^B, is below alpha.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "analysis/clusters.h"
#include "analysis/noise_null.h"
#include "analysis/spectrum.h"
#include "analysis/wavelet.h"

namespace riser::analysis {

struct SignalAnalysisOptions {
  double sigma = 2;               // Soong's k: threshold mean + k sigma
  std::size_t welch_segment = 0;  // WelchOptions::segment_length (0: 8 half-overlapping)
  MraOptions mra;                 // db4, 7 levels, periodization (levels <= DwtMaxLevel)
  WaveletClusterOptions wavelet;  // peak counting in the cluster band
  double max_cluster_hz = 0;      // > 0: only levels whose band starts below it; 0: no cap
  std::size_t null_permutations = 200;
  std::uint64_t null_seed = kDefaultNullSeed;
  double cluster_z = 3;              // temporal structure: frequency_z < -cluster_z
  double alpha = 0.01;               // family-wise level of the band and peak tests
  double counting_noise_factor = 2;  // counting noise: dispersion_index < this
  // Signal variance over its Poisson counting floor, when known (the solver's probes); empty for a
  // measured record, whose counting statistics riser does not know.
  std::optional<double> dispersion_index;
};

// Soong's statistics of the permuted copies.
struct ClusterNull {
  std::size_t permutations = 0;
  std::uint64_t seed = 0;
  NullSpread time_fraction;
  NullSpread frequency_hz;
  NullSpread mean_duration_s;  // over the copies with at least one cluster
  // (frequency_hz - null mean) / null sd; 0 when the null's sd is 0.
  double frequency_z = 0;
};

// Is what the statistics describe distinguishable from noise?
struct NoiseVerdict {
  bool temporal_structure = false;  // the cluster frequency test above
  std::optional<double> dispersion_index;
  bool counting_noise = false;  // dispersion_index < counting_noise_factor
  bool noise_dominated = true;  // !temporal_structure || counting_noise
  std::string reason;           // why it is noise-dominated; empty otherwise
};

// One spectrum and the significance of its largest bin.
struct SpectrumPeak {
  Spectrum spectrum;
  double white_noise_psd = 0;  // 2 var / fs: the flat level of white noise of the same variance
  double peak_hz = 0;          // frequency of the largest bin, DC excluded (0 if none)
  double peak_psd = 0;
  double p_value = 1;  // Sidak-adjusted over the bins searched
  bool significant = false;
  // The dominant frequency of Sec. 4, reported only for a significant peak.
  std::optional<double> dominant_hz() const {
    return significant ? std::optional<double>(peak_hz) : std::nullopt;
  }
};

// One detail level against white noise of the same variance.
struct LevelTest {
  int level = 0;
  FrequencyBand band;
  double variance = 0;              // DetailLevelEnergies of the signal
  double white_noise_variance = 0;  // the copies' mean: what white noise of these values puts there
  double null_sd = 0;               // the copies' standard deviation
  double p_value = 1;               // Bonferroni-adjusted (times the number of levels), <= 1
  bool significant = false;         // p_value < alpha (and inside max_cluster_hz when capped)
};

struct WaveletBandTest {
  std::vector<LevelTest> levels;  // j = 1..L
  // The cluster band: the significant level with the largest excess over white noise; 0 when no
  // level is significant ("no cluster band"), and then nothing is counted.
  int cluster_level = 0;
  FrequencyBand significant_band;  // union of the significant levels' bands (if any)
  std::optional<WaveletClusterEstimate> estimate;  // the count in the cluster band
};

struct SignalAnalysis {
  ClusterStats clusters;
  ClusterNull null;
  NoiseVerdict verdict;
  SpectrumPeak welch;        // Welch PSD (options.welch_segment)
  SpectrumPeak periodogram;  // the whole record as one Hann segment (the paper's FFT)
  std::optional<Mra> mra;    // absent when the record is too short for one level
  WaveletBandTest wavelet;
};

// The analysis above. Requires N >= 2 and rate_hz > 0; an unknown wavelet or more levels than
// the record allows throw std::invalid_argument (levels < 1: no wavelet analysis).
SignalAnalysis AnalyzeSignal(std::span<const double> x, double rate_hz,
                             const SignalAnalysisOptions& options = {});

}  // namespace riser::analysis
