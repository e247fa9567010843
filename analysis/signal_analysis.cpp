#include "analysis/signal_analysis.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "analysis/statistics.h"

namespace riser::analysis {
namespace {

std::string Fmt(const char* format, double a, double b = 0) {
  char buf[160];
  std::snprintf(buf, sizeof buf, format, a, b);
  return buf;
}

// Index of the largest bin, DC excluded; 0 when the spectrum has no other bin.
std::size_t PeakBin(const Spectrum& s) {
  std::size_t best = 0;
  for (std::size_t k = 1; k < s.psd.size(); ++k)
    if (best == 0 || s.psd[k] > s.psd[best]) best = k;
  return best;
}

// Collects what the tests need from one spectrum of a copy: every bin from 2 up (bin 0 holds the
// removed mean, bin 1 part of it: docs/analysis.md).
void AddBins(const Spectrum& s, std::vector<double>& pool) {
  for (std::size_t k = 2; k < s.psd.size(); ++k) pool.push_back(s.psd[k]);
}

// The peak of the observed spectrum against the pooled bins of the copies.
SpectrumPeak TestPeak(Spectrum s, double variance, double rate_hz, const std::vector<double>& pool,
                      double alpha) {
  SpectrumPeak out;
  out.white_noise_psd = 2.0 * variance / rate_hz;
  const std::size_t k = PeakBin(s);
  // Without copies (null_permutations < 2) there is no white-noise spread to test against: no
  // peak is significant.
  if (k > 0 && pool.size() >= 2) {
    out.peak_hz = s.freq_hz[k];
    out.peak_psd = s.psd[k];
    const NullSpread bins = SpreadOf(pool);
    const double p_bin = ScaledChiSquareUpperTail(out.peak_psd, bins.mean, bins.sd * bins.sd);
    const double searched = static_cast<double>(s.psd.size() - 1);
    // Sidak: P(max of B independent bins >= peak) = 1 - (1 - p)^B, by log1p for small p.
    out.p_value = -std::expm1(searched * std::log1p(-std::min(p_bin, 1.0 - 1e-300)));
    if (p_bin >= 1.0) out.p_value = 1.0;
    out.significant = out.p_value < alpha;
  }
  out.spectrum = std::move(s);
  return out;
}

}  // namespace

SignalAnalysis AnalyzeSignal(std::span<const double> x, double rate_hz,
                             const SignalAnalysisOptions& o) {
  if (x.size() < 2) throw std::invalid_argument("the analysis needs at least 2 samples");
  if (!(rate_hz > 0)) throw std::invalid_argument("sampling rate must be > 0");
  SignalAnalysis a;
  a.clusters = DetectClusters(x, rate_hz, o.sigma);
  const double variance = a.clusters.stddev * a.clusters.stddev;
  const WelchOptions welch{.segment_length = o.welch_segment};
  const WelchOptions whole{.segment_length = x.size()};

  const auto wavelet = WaveletByName(o.mra.wavelet);
  if (!wavelet) throw std::invalid_argument("unknown wavelet '" + o.mra.wavelet + "' (db1..db20)");
  const bool with_mra = o.mra.levels >= 1;
  if (with_mra) a.mra = MultiResolution(x, rate_hz, o.mra);  // throws for too many levels
  const auto levels = static_cast<std::size_t>(with_mra ? o.mra.levels : 0);

  // The copies: Soong's statistics, level energies and both spectra of each.
  std::vector<double> copy, tf, fr, dur, welch_pool, whole_pool;
  std::vector<std::vector<double>> energy(levels);
  for (std::size_t c = 0; c < o.null_permutations; ++c) {
    PermutedCopy(x, o.null_seed, c, copy);
    const ClusterStats cs = DetectClusters(copy, rate_hz, o.sigma);
    tf.push_back(cs.time_fraction);
    fr.push_back(cs.frequency_hz);
    if (cs.count > 0) dur.push_back(cs.mean_duration_s);
    AddBins(WelchPsd(copy, rate_hz, welch), welch_pool);
    AddBins(WelchPsd(copy, rate_hz, whole), whole_pool);
    if (with_mra) {
      const auto e = DetailLevelEnergies(copy, *wavelet, o.mra.mode, o.mra.levels);
      for (std::size_t j = 0; j < levels; ++j) energy[j].push_back(e[j]);
    }
  }
  a.null.permutations = o.null_permutations;
  a.null.seed = o.null_seed;
  a.null.time_fraction = SpreadOf(tf);
  a.null.frequency_hz = SpreadOf(fr);
  a.null.mean_duration_s = SpreadOf(dur);
  if (a.null.frequency_hz.sd > 0)
    a.null.frequency_z =
        (a.clusters.frequency_hz - a.null.frequency_hz.mean) / a.null.frequency_hz.sd;

  // The verdict.
  NoiseVerdict& v = a.verdict;
  v.temporal_structure = a.null.frequency_hz.sd > 0 && a.null.frequency_z < -o.cluster_z;
  v.dispersion_index = o.dispersion_index;
  v.counting_noise = o.dispersion_index && *o.dispersion_index < o.counting_noise_factor;
  v.noise_dominated = !v.temporal_structure || v.counting_noise;
  if (v.counting_noise) {
    v.reason = Fmt("counting noise: variance %.3g x its Poisson floor (< %.3g)",
                   *o.dispersion_index, o.counting_noise_factor);
  }
  if (!v.temporal_structure) {
    if (!v.reason.empty()) v.reason += "; ";
    if (a.clusters.count == 0 && a.null.frequency_hz.mean == 0) {
      v.reason += "no clusters in the signal or its permuted copies";
    } else {
      v.reason += Fmt("no temporal structure: cluster frequency %.3g Hz within %.3g sd",
                      a.clusters.frequency_hz, o.cluster_z) +
                  Fmt(" of the permuted signal's %.3g +- %.3g Hz", a.null.frequency_hz.mean,
                      a.null.frequency_hz.sd);
    }
  }

  a.welch = TestPeak(WelchPsd(x, rate_hz, welch), variance, rate_hz, welch_pool, o.alpha);
  a.periodogram = TestPeak(WelchPsd(x, rate_hz, whole), variance, rate_hz, whole_pool, o.alpha);

  if (with_mra) {
    const auto observed = DetailLevelEnergies(x, *wavelet, o.mra.mode, o.mra.levels);
    WaveletBandTest& w = a.wavelet;
    double best_excess = 0;
    for (std::size_t j = 1; j <= levels; ++j) {
      LevelTest t;
      t.level = static_cast<int>(j);
      t.band = a.mra->detail_band[j - 1];
      t.variance = observed[j - 1];
      const NullSpread s = SpreadOf(energy[j - 1]);
      t.white_noise_variance = s.mean;
      t.null_sd = s.sd;
      t.p_value = std::min(1.0, static_cast<double>(levels) *
                                    ScaledChiSquareUpperTail(t.variance, s.mean, s.sd * s.sd));
      const bool admissible = !(o.max_cluster_hz > 0) || t.band.low_hz < o.max_cluster_hz;
      t.significant = admissible && o.null_permutations >= 2 && t.p_value < o.alpha;
      if (t.significant) {
        if (w.cluster_level == 0) {
          w.significant_band = t.band;
        } else {
          w.significant_band.low_hz = std::min(w.significant_band.low_hz, t.band.low_hz);
          w.significant_band.high_hz = std::max(w.significant_band.high_hz, t.band.high_hz);
        }
        const double excess = t.variance - t.white_noise_variance;
        if (w.cluster_level == 0 || excess > best_excess) {
          w.cluster_level = t.level;
          best_excess = excess;
        }
      }
      w.levels.push_back(t);
    }
    if (w.cluster_level > 0)
      w.estimate = CountWaveletClusters(*a.mra, rate_hz, w.cluster_level, o.wavelet);
  }
  return a;
}

}  // namespace riser::analysis
