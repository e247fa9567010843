// Modified Nanbu scheme, Eq. (4)-(5) of the seed paper (after Yonemura, Tanaka and Tsuji).
//
// For parcel i of a group of N_p parcels one uniform R picks the candidate k = int(R N_p) + 1
// (1-based) and the same R decides: collide if R > k / N_p - P_ki. Given k, R is uniform on
// [(k-1)/N_p, k/N_p), so the collision with k happens with probability N_p P_ki / N_p = P_ki as
// long as N_p P_ki <= 1 (the driver's guard sub-cycles until it is); k = i has P_ii = 0. Written
// as: frac = R N_p - (k - 1) in [0, 1), collide if frac > 1 - N_p P_ki.
//
// Only i's velocity and spin change. All partners are read from the velocities at the start of
// the sub-step (cell.u/v/w stay untouched while the changes are collected in cell.updates and
// applied at the end), so the outcome does not
// depend on the order in which parcels are visited, and so not on threads.
#include <cstddef>

#include "solver/collision_schemes.h"

namespace riser::solver {

SubstepTally NanbuSubstep(CellParcels& cell, const SubstepInput& in) {
  SubstepTally t;
  cell.updates.clear();
  const double* u = cell.u;
  const double* v = cell.v;
  const double* w = cell.w;
  // The partner draws first: those of the step's first sub-step were drawn for all parcels
  // at once (in.draws); later sub-steps draw the cell's at once (PartnerRng::UniformBatch, four
  // parcels per AVX2 pass). Each is a pure function of (seed, step, id, sub-step), so they are
  // the values the loop below would draw one by one.
  // The ids and the step were checked against the generator's counter by CollideSorted's pass
  // for sub-step 0 (the sub-step, below max_substeps, always fits), so the batch's check is not
  // needed here.
  const double* draws = in.draws;
  if (!draws) {
    cell.draws.resize(cell.n);
    static_cast<void>(in.partner->UniformBatch(in.step, static_cast<std::uint32_t>(in.substep),
                                               cell.id, cell.n, cell.draws.data()));
    draws = cell.draws.data();
  }
  for (std::size_t g = 0; g < cell.groups(); ++g) {
    const std::size_t b = cell.group_begin[g];
    const std::size_t e = cell.group_begin[g + 1];
    const std::size_t np = e - b;
    if (np < 2) continue;
    const double npd = static_cast<double>(np);
    const double p_per_g = in.rate_dt / (npd - 1.0);  // P_ik / |g_ik|
    const double inv_np_p = 1.0 / (npd * p_per_g);    // |g| at which N_p P_ik = 1
    for (std::size_t i = b; i < e; ++i) {
      const double r = draws[i];
      const double x = r * npd;
      std::size_t kk = static_cast<std::size_t>(x);
      if (kk >= np) kk = np - 1;
      const std::size_t k = b + kk;
      if (k == i) continue;
      const double frac = x - static_cast<double>(kk);
      const double gx = u[i] - u[k];
      const double gy = v[i] - v[k];
      const double gsq = gx * gx + gy * gy;
      // Cheap rejection before the square root: frac > 1 - N_p P needs N_p P > 1 - frac.
      const double need = (1.0 - frac) * inv_np_p;
      if (gsq <= need * need) continue;
      double nx = 0, ny = 0;
      if (!ImpactNormal(gx, gy, in.normal->Uniform(in.step, cell.id[i], in.substep), nx, ny)) {
        continue;
      }
      const ImpulseChange c =
          HardSphereImpulse(*in.model, nx, ny, u[i], v[i], w[i], u[k], v[k], w[k]);
      if (c.regime == ContactRegime::kSeparating) continue;
      cell.updates.push_back({i, c.du, c.dv, c.domega});
      ++t.events;
      ++t.parcel_collisions;
      Tally(t, c.regime);
    }
  }
  for (const NanbuUpdate& up : cell.updates) {
    cell.u[up.slot] += up.du;
    cell.v[up.slot] += up.dv;
    cell.w[up.slot] += up.dw;
  }
  return t;
}

}  // namespace riser::solver
