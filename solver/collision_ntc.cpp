// Bird's no-time-counter (NTC) scheme, per collision group of N_p parcels.
//
// Every pair (i, k) of the group must collide with the probability of Eq. (2) as normalised by
// the driver, P_ik = rate_dt |g_ik| / (N_p - 1). With a bound gmax >= |g_ik| for all pairs,
// NTC draws N_sel = 1/2 N_p (N_p - 1) (rate_dt / (N_p - 1)) gmax = 1/2 N_p rate_dt gmax candidate
// pairs uniformly (stochastically rounded) and accepts each with |g| / gmax: the pair probability
// is N_sel / (N_p (N_p - 1) / 2) |g| / gmax = P_ik. Both partners change, one collision after
// the other, so momentum is conserved per collision (to rounding) and energy too when e = 1 and
// there is no friction. gmax = c1 + c2, the two largest speeds about the group's mean velocity
// (|v_i - v_k| <= |c_i| + |c_k|), computed by the driver at the start of the sub-step; it needs no
// state across steps (restart-safe). Collisions within the sub-step can, rarely, raise a pair's
// |g| above it: such a pair is accepted with probability 1 and counted (ntc_bound_exceeded).
//
// Random numbers: kNtcSelection keyed by (step, group key, substep << 40 | selection); the group
// key is the global index of the group's first sub-cell, a pure function of the grid.
#include <cmath>
#include <cstddef>

#include "solver/collision_schemes.h"

namespace riser::solver {

namespace {

constexpr std::uint64_t kRoundingDraw = (std::uint64_t{1} << 40) - 1;

// N_sel = 1/2 N_p rate_dt gmax candidate pairs of the group with key `key`, stochastically
// rounded with the group's rounding draw.
std::uint64_t SelectionCount(const SubstepInput& in, std::uint64_t key, std::uint64_t base,
                             double npd, double gmax) {
  const double sel_real = 0.5 * npd * in.rate_dt * gmax;
  double sel_floor = std::floor(sel_real);
  if (in.selection->Uniform(in.step, key, base | kRoundingDraw) < sel_real - sel_floor) {
    sel_floor += 1.0;
  }
  return static_cast<std::uint64_t>(sel_floor);
}

// The selections of group g (N_p >= 2, gmax > 0): pair (i, k) uniform, accepted with |g| / gmax;
// both partners change, one collision after the other.
void CollideGroup(CellParcels& cell, const SubstepInput& in, std::size_t g, SubstepTally& t) {
  double* u = cell.u;
  double* v = cell.v;
  double* omega = cell.omega;
  const std::size_t b = cell.group_begin[g];
  const std::size_t np = cell.group_begin[g + 1] - b;
  const double gmax = cell.group_gmax[g];
  const double npd = static_cast<double>(np);
  const std::uint64_t key = cell.group_key[g];
  const std::uint64_t base = in.substep << 40;
  const std::uint64_t nsel = SelectionCount(in, key, base, npd, gmax);
  for (std::uint64_t s = 0; s < nsel; ++s) {
    double r[4];
    in.selection->Uniform4(in.step, key, base | s, r);
    std::size_t i = static_cast<std::size_t>(r[0] * npd);
    if (i >= np) i = np - 1;
    std::size_t k = static_cast<std::size_t>(r[1] * (npd - 1.0));
    if (k >= np - 1) k = np - 2;
    if (k >= i) ++k;
    i += b;
    k += b;
    const double gx = u[i] - u[k];
    const double gy = v[i] - v[k];
    const double gsq = gx * gx + gy * gy;
    const double lim = r[2] * gmax;
    if (gsq <= lim * lim) continue;
    if (gsq > gmax * gmax) ++t.ntc_bound_exceeded;
    double nx = 0, ny = 0;
    if (!ImpactNormal(gx, gy, in.normal->Uniform(in.step, key, base | s), nx, ny)) continue;
    const ImpulseChange c =
        HardSphereImpulse(*in.model, nx, ny, u[i], v[i], omega[i], u[k], v[k], omega[k]);
    if (c.regime == ContactRegime::kSeparating) continue;
    u[i] += c.du;
    v[i] += c.dv;
    u[k] -= c.du;
    v[k] -= c.dv;
    omega[i] += c.domega;
    omega[k] += c.domega;
    ++t.events;
    t.parcel_collisions += 2;
    Tally(t, c.regime);
  }
}

}  // namespace

SubstepTally NtcSubstep(CellParcels& cell, const SubstepInput& in) {
  SubstepTally t;
  for (std::size_t g = 0; g < cell.groups(); ++g) {
    const std::size_t np = cell.group_begin[g + 1] - cell.group_begin[g];
    if (np < 2 || !(cell.group_gmax[g] > 0.0)) continue;
    CollideGroup(cell, in, g, t);
  }
  return t;
}

}  // namespace riser::solver
