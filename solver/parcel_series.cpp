#include "solver/parcel_series.h"

#include <cmath>

#include "solver/drag_difelice.h"
#include "solver/parcel_motion.h"

namespace riser::solver {

namespace {

// The step of slot q into the block: its new state and its impulse.
inline void StoreStep(const TranslationStep& s, int q, ParcelBlock& b) {
  b.new_x[q] = s.x;
  b.new_y[q] = s.y;
  b.new_u[q] = s.u;
  b.new_v[q] = s.v;
  b.impulse_x[q] = s.jx;
  b.impulse_y[q] = s.jy;
}

// The series branch of the exponential step for every slot of the block, in packets (slots that
// it does not cover are overwritten by FinishParcel).
void SeriesStep(const StepConstants& c, const ParcelState& p, std::size_t first, int nb,
                ParcelBlock& b) {
#pragma omp simd
  for (int q = 0; q < nb; ++q) {
    const std::size_t k = first + q;
    const double h = c.dt * (c.inv_m * b.drag_k[q]);
    double phi1, phi2;
    ExponentialPhiSeries(h, phi1, phi2);
    const TranslationStep s =
        TranslateExponential(p.x[k], p.y[k], p.u[k], p.v[k], b.gas_u[q], b.gas_v[q], b.accel_x[q],
                             b.accel_y[q], h, phi1, phi2, c.m, c.dt);
    StoreStep(s, q, b);
  }
}

// Translate for parcel k in slot q, with the Picard corrector where h exceeds its threshold: K at
// the step-averaged slip of the previous pass (the scalar law, in double throughout).
void FinishParcel(const StepConstants& c, const ParcelState& p, std::size_t k, int q,
                  ParcelBlock& b) {
  const double x = p.x[k], y = p.y[k], u = p.u[k], v = p.v[k];
  const double ug = b.gas_u[q], vg = b.gas_v[q], ax = b.accel_x[q], ay = b.accel_y[q];
  double inv_tau = c.inv_m * b.drag_k[q];
  const double h = c.dt * inv_tau;
  TranslationStep s = Translate(x, y, u, v, ug, vg, ax, ay, inv_tau, c.m, c.dt, c.integration);
  if (c.integration == DragIntegration::kExponential && h > c.corrector_min_h) {
    const double log_eps = std::log(b.eps_g[q]);
    for (int pass = 0; pass < c.corrector_passes; ++pass) {
      const double bx = ug - (s.x - x) * c.inv_dt, by = vg - (s.y - y) * c.inv_dt;
      inv_tau = c.inv_m * DiFeliceDragCoefficient(c.d_p, c.rho_g, c.mu_g, b.eps_g[q], log_eps,
                                                  std::sqrt(bx * bx + by * by));
      s = Translate(x, y, u, v, ug, vg, ax, ay, inv_tau, c.m, c.dt, c.integration);
    }
  }
  StoreStep(s, q, b);
  b.drag_rate[q] = inv_tau;
}

}  // namespace

void DragCoefficientsOfBlock(const StepConstants& c, int nb, ParcelBlock& b) {
  for (int q = nb; q < ParcelBlock::kSize; ++q) b.eps_g[q] = 1.0, b.slip_sq[q] = 1.0;
  DiFeliceDragCoefficientBlock(c.d_p, c.rho_g, c.mu_g, b.eps_g, b.slip_sq, b.drag_k);
}

void StepBlock(const StepConstants& c, const ParcelState& p, std::size_t first, int nb,
               ParcelBlock& b) {
  const bool exponential = c.integration == DragIntegration::kExponential;
  if (exponential) SeriesStep(c, p, first, nb, b);
  if (c.rotation) {
#pragma omp simd
    for (int q = 0; q < nb; ++q) b.new_omega[q] = SpinAfter(p.omega[first + q], c.spin);
  } else {
    for (int q = 0; q < nb; ++q) b.new_omega[q] = p.omega[first + q];
  }
  for (int q = 0; q < nb; ++q) {
    const double inv_tau = c.inv_m * b.drag_k[q];
    const double h = c.dt * inv_tau;
    if (exponential && h < kExponentialSeriesMaxH && !(h > c.corrector_min_h)) {
      b.drag_rate[q] = inv_tau;
    } else {
      FinishParcel(c, p, first + q, q, b);
    }
  }
}

}  // namespace riser::solver
