// Daubechies wavelet multi-resolution analysis of a probe signal (Sec. 4 and Fig. 20 of the seed
// paper): the discrete wavelet transform, its inverse, and the decomposition of a signal into
// detail signals D1..DL and the approximation A_L, each at the full signal length, that add up to
// the signal. The transform follows PyWavelets' conventions exactly (filters, boundary modes,
// coefficient lengths and alignment), so `pywt.wavedec` / `pywt.waverec` give the same numbers.
#pragma once

#include <cstddef>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace riser::analysis {

// An orthogonal wavelet's four filters, in PyWavelets' naming.
struct Wavelet {
  std::string name;            // "db1" .. "db20"
  std::vector<double> dec_lo;  // analysis low-pass (scaling) filter, length F = 2N for dbN
  std::vector<double> dec_hi;  // analysis high-pass (wavelet) filter
  std::vector<double> rec_lo;  // synthesis low-pass, dec_lo reversed
  std::vector<double> rec_hi;  // synthesis high-pass, dec_hi reversed
  std::size_t length() const { return dec_lo.size(); }
};

// The Daubechies wavelet dbN, 1 <= N <= 20 (std::invalid_argument otherwise). The scaling filter
// is PyWavelets 1.1.1's `pywt.Wavelet('dbN').rec_lo` at 17 significant digits (exact doubles),
// embedded by tests/data/print_daubechies_table.py; normalised so that sum h_k = sqrt(2).
Wavelet Daubechies(int order);

// "dbN" (1..20) or "haar" (= db1); std::nullopt for anything else.
std::optional<Wavelet> WaveletByName(std::string_view name);

// Signal extension at the record's ends, as PyWavelets' modes of the same name:
// periodization: the signal is one period of a periodic signal (padded with its last sample to
//   even length); ceil(N/2) coefficients per level; the transform is orthogonal.
// symmetric: half-sample mirror (x[-1] = x[0]); zero: zeros outside; constant: edge values
//   repeated; periodic: period N; reflect: whole-sample mirror (x[-1] = x[1]). These give
//   floor((N + F - 1) / 2) coefficients per level.
enum class WaveletMode { kPeriodization, kSymmetric, kZero, kConstant, kPeriodic, kReflect };
std::optional<WaveletMode> ParseWaveletMode(std::string_view name);
const char* WaveletModeName(WaveletMode mode);

// Number of coefficients of one DWT level of a signal of n samples (pywt.dwt_coeff_len).
std::size_t DwtCoeffLength(std::size_t n, std::size_t filter_length, WaveletMode mode);

// Deepest useful level, floor(log2(n / (F - 1))), as pywt.dwt_max_level; 0 if n < F - 1.
int DwtMaxLevel(std::size_t n, std::size_t filter_length);

// One DWT level: approx[o] = sum_j dec_lo[j] x_ext[2 o + 1 - j] (periodization: index F/2 + 2 o -
// j, modulo the padded length), detail likewise with dec_hi; as pywt.dwt. Requires x.size() >= 2.
void Dwt(std::span<const double> x, const Wavelet& w, WaveletMode mode, std::vector<double>& approx,
         std::vector<double>& detail);

// One inverse level, as pywt.idwt: the transpose of Dwt's filtering without the extension (the
// "valid" part of the upsampled synthesis convolution), 2 n - F + 2 samples; periodization: the
// exact inverse, 2 n samples. An empty span stands for zeros. approx and detail must otherwise
// have equal lengths.
std::vector<double> Idwt(std::span<const double> approx, std::span<const double> detail,
                         const Wavelet& w, WaveletMode mode);

// Multi-level DWT as pywt.wavedec: {cA_L, cD_L, cD_{L-1}, ..., cD_1}. Requires
// 1 <= levels <= DwtMaxLevel (std::invalid_argument naming the limit otherwise).
std::vector<std::vector<double>> Wavedec(std::span<const double> x, const Wavelet& w,
                                         WaveletMode mode, int levels);

// Inverse of Wavedec as pywt.waverec (an approximation one longer than the next detail is trimmed
// to it). An empty entry stands for zero coefficients of the length Wavedec gives.
std::vector<double> Waverec(const std::vector<std::vector<double>>& coeffs, const Wavelet& w,
                            WaveletMode mode, std::size_t n);

struct FrequencyBand {
  double low_hz = 0;   // lower edge, Hz
  double high_hz = 0;  // upper edge, Hz
};

struct MraOptions {
  std::string wavelet = "db4";  // Daubechies family as in the paper; db4 and 7 levels as Fig. 20
  int levels = 7;               // L
  // Periodization is the default because it makes the transform orthogonal: D1..DL and A_L are
  // orthogonal projections of the signal (exactly when N is a multiple of 2^L; otherwise the
  // padding of odd-length levels perturbs this slightly), so their energies add up to the
  // signal's and "the level with the largest variance" compares true shares of the variance.
  // The price is that the record's two ends are treated as neighbours, which disturbs about
  // F 2^j samples at each end of level j; symmetric (PyWavelets' default) avoids the wrap but
  // not the edge effect, and its components are not orthogonal.
  WaveletMode mode = WaveletMode::kPeriodization;
};

// The multi-resolution analysis of one signal.
struct Mra {
  std::string wavelet;  // e.g. "db4"
  WaveletMode mode = WaveletMode::kPeriodization;
  int levels = 0;                           // L
  std::vector<std::vector<double>> detail;  // detail[j-1] = D_j, N samples each, j = 1..L
  std::vector<double> approx;               // A_L, N samples; sum_j D_j + A_L = signal
  std::vector<FrequencyBand> detail_band;   // D_j: [fs / 2^(j+1), fs / 2^j], Hz
  FrequencyBand approx_band;                // A_L: [0, fs / 2^(L+1)], Hz
};

// Splits the signal into D1..DL and A_L, each the inverse transform of one level's coefficients
// alone (pywt.waverec with all other coefficients zero, trimmed to N). Bands are the nominal
// dyadic bands of an ideal half-band filter bank; the Daubechies filters overlap neighbouring
// bands. Throws std::invalid_argument for an unknown wavelet, N < 2, rate_hz <= 0 or a level count
// beyond DwtMaxLevel.
Mra MultiResolution(std::span<const double> x, double rate_hz, const MraOptions& options = {});

struct WaveletClusterOptions {
  // A positive peak counts as a cluster when the cluster-scale signal rises above its mean +
  // peak_sigma * sigma; the next one counts only after the signal has fallen back below its mean,
  // i.e. through the negative half-wave between clusters (the paper's "alternative larger positive
  // and negative peaks"), so ripples around the threshold are not counted twice. 0.5, not
  // Soong's 2: the band-passed cluster signal of a regular train is close to a sinusoid, which
  // never exceeds sqrt(2) sigma, and the decimated transform is shift-variant, so peak heights
  // vary from cluster to cluster by tens of percent; 2 sigma (or even 1 sigma) misses regular
  // clusters, 0.5 sigma keeps them and the re-arm at the mean rejects the ripples.
  double peak_sigma = 0.5;
};

// The cluster frequency read off the multi-resolution analysis in a given cluster band D_j
// (Sec. 4, Fig. 20: "the positive peaks represent the passing of a cluster"; "the particle cluster
// is a kind of low frequency slow wave"). Which level is the cluster band is decided by evidence,
// against white noise (signal_analysis.h, WaveletBandTest); this function only counts:
// 1. the cluster-scale signal is D_j + D_{j+1} + ... + D_L: the fluctuation with the finer
//    (dispersed-particle) scales and the remainder A_L removed, a band pass
//    [fs / 2^(L+1), fs / 2^j]. Counting in D_j alone would be enough for smooth clusters, whose
//    fundamental dominates, but for sharp clusters (short against their spacing) the harmonics
//    put the most energy in a band above the rate, where each cluster rings as several peaks;
//    adding the coarser details restores one bump per cluster;
// 2. its large positive peaks are counted as WaveletClusterOptions describes, and the cluster
//    frequency is that count over the observation time N / fs.
// This is a band-limited rate: clusters closer together than about one period of the cluster band
// merge into one peak, so for irregular (Poisson-like) arrivals it reads lower than Soong's
// count (20-50% low for Poisson trains of 0.75-5 Hz in 64-s synthetic records).
struct WaveletClusterEstimate {
  int level = 0;               // j of the cluster band D_j
  FrequencyBand band;          // the band of D_j, Hz
  FrequencyBand counted_band;  // band of the counted signal D_j + ... + D_L, Hz
  double threshold = 0;        // mean + peak_sigma * sigma of the counted signal
  double rearm_level = 0;      // its mean, to be crossed downwards between peaks
  std::size_t peaks = 0;       // counted positive peaks
  double frequency_hz = 0;     // peaks / (N / fs), clusters per second
};

// The count above in band D_level, 1 <= level <= mra.levels (std::invalid_argument otherwise).
WaveletClusterEstimate CountWaveletClusters(const Mra& mra, double rate_hz, int level,
                                            const WaveletClusterOptions& options = {});

// Energy per sample of each detail level's coefficients, sum_k d_jk^2 / N for j = 1..L (index
// j - 1) of Wavedec(x, ...): with periodization and N a multiple of 2^L this is exactly the
// variance (divisor N) of the component D_j, whose mean is zero; white noise of variance sigma^2
// puts sigma^2 n_j / N there, n_j the coefficients of level j (about sigma^2 / 2^j).
std::vector<double> DetailLevelEnergies(std::span<const double> x, const Wavelet& w,
                                        WaveletMode mode, int levels);

}  // namespace riser::analysis
