// Modified Nanbu scheme, Eq. (4)-(5) of the seed paper (after Yonemura, Tanaka and Tsuji).
//
// For parcel i of a group of N_p parcels one uniform R picks the candidate k = int(R N_p) + 1
// (1-based) and the same R decides: collide if R > k / N_p - P_ki. Given k, R is uniform on
// [(k-1)/N_p, k/N_p), so the collision with k happens with probability N_p P_ki / N_p = P_ki as
// long as N_p P_ki <= 1 (the driver's guard sub-cycles until it is); k = i has P_ii = 0. Written
// as: frac = R N_p - (k - 1) in [0, 1), collide if frac > 1 - N_p P_ki.
//
// Only i's collision is computed (its velocity and spin change). All partners are read from the
// velocities at the start of the sub-step (a group's velocities stay untouched while its changes
// are collected in cell.updates and are applied once the group is done; groups share no
// parcels), so the outcome does not depend on the order in which parcels are visited, and so not
// on threads.
//
// Group conservation (in.group_conservation, the default; a departure from the printed scheme,
// docs/dsmc.md). A one-sided collision changes the group's momentum by Delta = -(g.n) n, so the
// group mean velocity random-walks (variance E(g.n)^2 / N_p^2 = 4 theta / N_p^2 per collision)
// while nothing within the group restores it: each collision moves E(g.n)^2 / (2 N_p) of
// internal energy (about the group mean) into the mean motion. While parcels stay in their group
// for many collisions (dense gas: the sub-cell is many mean free paths wide) the group's internal
// temperature, which sets the rate, falls below theta by O(collisions per residence / N_p)
// (docs/dsmc.md, "Dense gas", has the measured deficit). After the group's updates:
//   1. momentum: subtract the mean of the group's changes, sum_i Delta_i / N_p, from every
//      member (the group's momentum is then its start value, to rounding);
//   2. energy: scale the velocities about the group mean so that the internal translational
//      energy is its start value plus half the pair energy change of each collision,
//      1/2 sum (g.Delta + |Delta|^2): a pair collision (both partners changed) changes the pair's
//      energy by g.Delta + |Delta|^2, and a one-sided collision changes i's by half of that on
//      average (zero when elastic and smooth, so the group's energy is then exact).
// Spins are left as the collision set them.
#include <cmath>
#include <cstddef>

#include "solver/collision_schemes.h"

namespace riser::solver {

namespace {

// The partner draws R of the cell's slots for this sub-step: those of the step's first sub-step
// were drawn for all parcels at once (in.draws); a later sub-step draws the cell's at once
// (PartnerRng::UniformBatch, four parcels per AVX2 pass). Each is a pure function of (seed,
// step, id, sub-step), so they are the values a draw per parcel would give. The ids and the
// step were checked against the generator's counter by the driver's pass for sub-step 0 (the
// sub-step, below max_substeps, always fits), so the batch's check is not needed here.
const double* PartnerDraws(CellParcels& cell, const SubstepInput& in) {
  if (in.draws) return in.draws;
  cell.substep_draws.resize(cell.n);
  static_cast<void>(in.partner->UniformBatch(in.step, static_cast<std::uint32_t>(in.substep),
                                             cell.id, cell.n, cell.substep_draws.data()));
  return cell.substep_draws.data();
}

// Eq. (4)-(5) for every parcel i of the group [b, e) of N_p >= 2 parcels, from the sub-step's
// starting velocities: i's velocity and spin changes are appended to cell.updates, not applied.
// Returns the sum over the group's collisions of g.Delta + |Delta|^2 [m^2/s^2].
double CollectGroupCollisions(CellParcels& cell, const SubstepInput& in, const double* draws,
                              std::size_t b, std::size_t e, SubstepTally& t) {
  const double* u = cell.u;
  const double* v = cell.v;
  const double* omega = cell.omega;
  const std::size_t np = e - b;
  const double npd = static_cast<double>(np);
  const double p_per_g = in.rate_dt / (npd - 1.0);  // P_ik / |g_ik| [s/m]
  const double inv_np_p = 1.0 / (npd * p_per_g);    // |g| at which N_p P_ik = 1 [m/s]
  double de_pairs = 0.0;
  for (std::size_t i = b; i < e; ++i) {
    const double x = draws[i] * npd;
    std::size_t kk = static_cast<std::size_t>(x);
    if (kk >= np) kk = np - 1;
    const std::size_t k = b + kk;
    if (k == i) continue;
    const double frac = x - static_cast<double>(kk);
    const double gx = u[i] - u[k];
    const double gy = v[i] - v[k];
    const double gsq = gx * gx + gy * gy;
    // Rejection before the square root: frac > 1 - N_p P needs N_p P > 1 - frac.
    const double need = (1.0 - frac) * inv_np_p;
    if (gsq <= need * need) continue;
    double nx = 0, ny = 0;
    if (!ImpactNormal(gx, gy, in.normal->Uniform(in.step, cell.id[i], in.substep), nx, ny)) {
      continue;
    }
    const ImpulseChange c =
        HardSphereImpulse(*in.model, nx, ny, u[i], v[i], omega[i], u[k], v[k], omega[k]);
    if (c.regime == ContactRegime::kSeparating) continue;
    cell.updates.push_back({i, c.du, c.dv, c.domega});
    de_pairs += gx * c.du + gy * c.dv + (c.du * c.du + c.dv * c.dv);
    ++t.events;
    ++t.parcel_collisions;
    Tally(t, c.regime);
  }
  return de_pairs;
}

// The printed scheme: cell.updates [first, last) added to their parcels.
void ApplyUpdates(CellParcels& cell, std::size_t first, std::size_t last) {
  for (std::size_t j = first; j < last; ++j) {
    const NanbuUpdate& up = cell.updates[j];
    cell.u[up.slot] += up.du;
    cell.v[up.slot] += up.dv;
    cell.omega[up.slot] += up.domega;
  }
}

// Sum over the group [b, e) of |c|^2, c = v - (um, vm) [m^2/s^2].
double SquaresAbout(const CellParcels& cell, std::size_t b, std::size_t e, double um, double vm) {
  double sum = 0;
  for (std::size_t j = b; j < e; ++j) {
    const double a = cell.u[j] - um;
    const double c = cell.v[j] - vm;
    sum += a * a + c * c;
  }
  return sum;
}

// Group conservation (file comment): cell.updates [first, last) applied to the group [b, e),
// then its momentum restored to the start value and its internal translational energy set to
// the start value plus de_pairs / 2 (sums of squares: twice the energy per unit mass).
void ApplyUpdatesConservingGroup(CellParcels& cell, std::size_t b, std::size_t e, std::size_t first,
                                 std::size_t last, double de_pairs) {
  const double npd = static_cast<double>(e - b);
  double su = 0, sv = 0;
  for (std::size_t j = b; j < e; ++j) {
    su += cell.u[j];
    sv += cell.v[j];
  }
  const double um = su / npd;
  const double vm = sv / npd;
  const double e0 = SquaresAbout(cell, b, e, um, vm);
  double du_sum = 0, dv_sum = 0;
  for (std::size_t j = first; j < last; ++j) {
    du_sum += cell.updates[j].du;
    dv_sum += cell.updates[j].dv;
  }
  ApplyUpdates(cell, first, last);
  // Velocities about the start mean with the group's momentum change removed: (u - um) - du_mean.
  const double du_mean = du_sum / npd;
  const double dv_mean = dv_sum / npd;
  double e1 = 0;
  for (std::size_t j = b; j < e; ++j) {
    const double a = (cell.u[j] - um) - du_mean;
    const double c = (cell.v[j] - vm) - dv_mean;
    e1 += a * a + c * c;
  }
  const double target = e0 + de_pairs;
  const double scale = e1 > 0.0 && target > 0.0 ? std::sqrt(target / e1) : 1.0;
  for (std::size_t j = b; j < e; ++j) {
    cell.u[j] = um + scale * ((cell.u[j] - um) - du_mean);
    cell.v[j] = vm + scale * ((cell.v[j] - vm) - dv_mean);
  }
}

}  // namespace

SubstepTally NanbuSubstep(CellParcels& cell, const SubstepInput& in) {
  SubstepTally t;
  cell.updates.clear();
  const double* draws = PartnerDraws(cell, in);
  for (std::size_t g = 0; g < cell.groups(); ++g) {
    const std::size_t b = cell.group_begin[g];
    const std::size_t e = cell.group_begin[g + 1];
    if (e - b < 2) continue;
    const std::size_t first = cell.updates.size();
    const double de_pairs = CollectGroupCollisions(cell, in, draws, b, e, t);
    const std::size_t last = cell.updates.size();
    if (last == first) continue;
    if (in.group_conservation) {
      ApplyUpdatesConservingGroup(cell, b, e, first, last, de_pairs);
    } else {
      ApplyUpdates(cell, first, last);
    }
  }
  return t;
}

}  // namespace riser::solver
