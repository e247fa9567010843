// Power spectral density of a probe signal by Welch's method (Fig. 19 of the seed paper) and its
// dominant frequency, the frequency "which corresponds to the highest values of spectra" (Sec. 4).
#pragma once

#include <cstddef>
#include <span>
#include <vector>

namespace riser::analysis {

struct WelchOptions {
  // Samples per segment; 0 picks the default: the longest even segment that gives exactly 8
  // half-overlapping segments, 2 floor(N / 9) (MATLAB pwelch's convention of 8 segments), so the
  // estimate averages 8 periodograms (about 15 degrees of freedom with a Hann window) while keeping
  // a resolution of about 4.5 / (N / fs): a 60 s record still resolves 0.08 Hz, enough for the
  // paper's 0.1-1 Hz dominant frequencies. Below 16 samples per segment the whole record is one
  // segment. A value larger than N is clamped to N (one segment, a Hann periodogram).
  std::size_t segment_length = 0;
};

struct Spectrum {
  std::vector<double> freq_hz;     // bin frequencies k fs / L, k = 0..L/2, Hz
  std::vector<double> psd;         // one-sided density, signal^2 / Hz; sum(psd) * df = variance
  double resolution_hz = 0;        // df = fs / L, Hz
  std::size_t segment_length = 0;  // L, samples
  std::size_t segments = 0;        // number of averaged segments
  double dominant_hz = 0;          // frequency of the largest psd value, DC excluded; 0 if L < 2
};

// Welch PSD: periodic Hann window, 50% overlap (hop L - floor(L/2)), each segment's mean removed,
// trailing samples that do not fill a segment dropped. Density scaling 1 / (fs sum w^2) and the
// one-sided doubling of every bin except DC and Nyquist make sum(psd) df equal, exactly, the mean
// over segments of sum (w x)^2 / sum w^2, the window-weighted variance, which estimates the
// signal's variance. Removing each segment's mean before windowing also takes part of the lowest
// bins: for white noise the DC bin keeps 1/6 and bin 1 keeps 5/6 of the flat density (see
// AnalysisSpectrum.WhiteNoiseIsFlatAtTwiceVarianceOverRate), which is why the dominant frequency
// ignores DC; read the spectrum from bin 2 (2 fs / L) up. FFTs by FFTW3 (r2c). Requires N >= 2 and
// rate_hz > 0 (std::invalid_argument). Thread-safe: FFTW plan creation and destruction are
// serialised by a mutex.
Spectrum WelchPsd(std::span<const double> x, double rate_hz, const WelchOptions& options = {});

// The default segment length of WelchOptions for a signal of n samples.
std::size_t DefaultWelchSegment(std::size_t n);

}  // namespace riser::analysis
