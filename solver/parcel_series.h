// The step of Eq. (12)-(17) for a block of parcels in ParcelPush::Move, from the gas that
// GatherBlock found at them (parcel_gather.h): the drag law (Eq. 13-16) for the whole block, the
// series branch of the exponential step (parcel_motion.h) and the spin (corrected Eq. 17) in
// packets, and its finish, parcel by parcel, for the parcels the series branch does not cover
// (h >= kExponentialSeriesMaxH, h above the corrector threshold, or the explicit scheme).
//
// The packet loops are straight-line and do Translate's operations in its order, so a parcel
// gets the same bits in a block as alone (docs/determinism.md). Walls, wrap and deposits are the
// driver's.
#pragma once

#include <cstddef>

#include "solver/case_params.h"
#include "solver/parcel_block.h"
#include "solver/rotation_dennis.h"

namespace riser::solver {

// The constants of one parcel step.
struct StepConstants {
  double dt = 0;      // step [s]
  double inv_dt = 0;  // 1 / dt [1/s]
  double m = 0;       // mass of one real particle [kg]
  double inv_m = 0;   // 1 / m [1/kg]
  double d_p = 0;     // particle diameter [m]
  double rho_g = 0;   // gas density [kg/m^3]
  double mu_g = 0;    // gas viscosity [Pa s]
  DragIntegration integration = DragIntegration::kExponential;
  int corrector_passes = 0;    // Picard passes of K at the step-averaged slip
  double corrector_min_h = 0;  // ... only where h = dt K / m exceeds this
  bool rotation = true;        // corrected Eq. (17) spin decay (off: spin kept)
  DennisSpinStep spin;         // the spin decay over dt
};

// Eq. (13)-(16): b.drag_k[0..nb) from b.eps_g and b.slip_sq, for the whole block at once
// (DiFeliceDragCoefficientBlock). Fills the unused slots [nb, kSize) with harmless inputs.
void DragCoefficientsOfBlock(const StepConstants& c, int nb, ParcelBlock& b);

// Eq. (12)-(17) for parcels [first, first + nb) of p: b.new_x .. b.new_omega, b.impulse_x,
// b.impulse_y and b.drag_rate[0..nb), from b's gather and drag coefficient.
void StepBlock(const StepConstants& c, const ParcelState& p, std::size_t first, int nb,
               ParcelBlock& b);

}  // namespace riser::solver
