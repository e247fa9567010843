#include "analysis/spectrum.h"

#include <fftw3.h>

#include <cmath>
#include <memory>
#include <mutex>
#include <numbers>
#include <stdexcept>

namespace riser::analysis {
namespace {

// FFTW's planner keeps global state; only fftw_execute* is thread-safe, so plan creation and
// destruction go through this lock.
std::mutex& FftwPlannerMutex() {
  static std::mutex m;
  return m;
}

struct FftwFree {
  void operator()(void* p) const { fftw_free(p); }
};

// One r2c plan of length L with its own buffers; executing it needs no lock.
class RealFft {
 public:
  explicit RealFft(std::size_t n)
      : in_(static_cast<double*>(fftw_malloc(sizeof(double) * n))),
        out_(static_cast<fftw_complex*>(fftw_malloc(sizeof(fftw_complex) * (n / 2 + 1)))) {
    if (!in_ || !out_) throw std::bad_alloc();
    std::lock_guard<std::mutex> lock(FftwPlannerMutex());
    // FFTW_ESTIMATE: one transform per segment of one signal does not repay measuring plans.
    plan_ = fftw_plan_dft_r2c_1d(static_cast<int>(n), in_.get(),
                                 reinterpret_cast<fftw_complex*>(out_.get()), FFTW_ESTIMATE);
    if (!plan_) throw std::runtime_error("FFTW could not create an r2c plan");
  }
  ~RealFft() {
    std::lock_guard<std::mutex> lock(FftwPlannerMutex());
    fftw_destroy_plan(plan_);
  }
  RealFft(const RealFft&) = delete;
  RealFft& operator=(const RealFft&) = delete;

  double* input() { return in_.get(); }
  const fftw_complex* output() const { return reinterpret_cast<const fftw_complex*>(out_.get()); }
  void Execute() { fftw_execute(plan_); }

 private:
  std::unique_ptr<double, FftwFree> in_;  // n real inputs, SIMD-aligned
  std::unique_ptr<void, FftwFree> out_;   // n/2 + 1 complex outputs
  fftw_plan plan_ = nullptr;              // r2c plan from in_ to out_
};

}  // namespace

std::size_t DefaultWelchSegment(std::size_t n) {
  const std::size_t l = 2 * (n / 9);
  // Below 16 samples a segment resolves almost nothing; fall back to one periodogram.
  return l < 16 ? n : l;
}

Spectrum WelchPsd(std::span<const double> x, double rate_hz, const WelchOptions& options) {
  const std::size_t n = x.size();
  if (n < 2) throw std::invalid_argument("a spectrum needs at least 2 samples");
  if (!(rate_hz > 0)) throw std::invalid_argument("sampling rate must be > 0");
  std::size_t l = options.segment_length == 0 ? DefaultWelchSegment(n) : options.segment_length;
  if (l > n) l = n;
  if (l < 2) throw std::invalid_argument("Welch segment length must be >= 2");

  // Periodic Hann window: w_m = sin^2(pi m / L), which sums to a constant at 50% overlap.
  std::vector<double> w(l);
  double w2 = 0;
  for (std::size_t m = 0; m < l; ++m) {
    const double s = std::sin(std::numbers::pi * static_cast<double>(m) / static_cast<double>(l));
    w[m] = s * s;
    w2 += w[m] * w[m];
  }
  const std::size_t hop = l - l / 2;
  const std::size_t segments = 1 + (n - l) / hop;
  const std::size_t bins = l / 2 + 1;

  Spectrum sp;
  sp.segment_length = l;
  sp.segments = segments;
  sp.resolution_hz = rate_hz / static_cast<double>(l);
  sp.freq_hz.resize(bins);
  sp.psd.assign(bins, 0.0);
  for (std::size_t k = 0; k < bins; ++k) sp.freq_hz[k] = static_cast<double>(k) * sp.resolution_hz;

  RealFft fft(l);
  for (std::size_t s = 0; s < segments; ++s) {
    const double* seg = x.data() + s * hop;
    double mean = 0;
    for (std::size_t m = 0; m < l; ++m) mean += seg[m];
    mean /= static_cast<double>(l);
    double* in = fft.input();
    for (std::size_t m = 0; m < l; ++m) in[m] = (seg[m] - mean) * w[m];
    fft.Execute();
    const fftw_complex* out = fft.output();
    for (std::size_t k = 0; k < bins; ++k)
      sp.psd[k] += out[k][0] * out[k][0] + out[k][1] * out[k][1];
  }
  const double scale = 1.0 / (rate_hz * w2 * static_cast<double>(segments));
  for (std::size_t k = 0; k < bins; ++k) {
    // One-sided: bins 1..ceil(L/2)-1 stand for +f and -f; DC and (even L) Nyquist appear once.
    const bool paired = k > 0 && !(l % 2 == 0 && k == l / 2);
    sp.psd[k] *= scale * (paired ? 2.0 : 1.0);
  }
  std::size_t best = 0;
  for (std::size_t k = 1; k < bins; ++k)
    if (best == 0 || sp.psd[k] > sp.psd[best]) best = k;
  sp.dominant_hz = sp.freq_hz[best];
  return sp;
}

}  // namespace riser::analysis
