// The coupled riser step of the seed paper (docs/architecture.md, "One solver step"): gas (Eq.
// 6-11), parcel push with drag, buoyancy, gravity, rotation and walls (Eq. 12-17, 27, 30-31),
// inflow and outflow, DSMC collisions (Eq. 1-5, 18-26), and the deposition of the drag reaction and
// the solids fraction (Eq. 10, 28-29). Each sub-model runs only when the case switches it on.
#pragma once

#include <cstdint>

#include "solver/case_params.h"
#include "solver/collision_dsmc.h"
#include "solver/fields.h"
#include "solver/gas_solver.h"
#include "solver/parcel_push.h"
#include "solver/parcels.h"
#include "solver/state_archive.h"

namespace riser::solver {

// Wall time spent in each part of the step, summed over steps [s].
struct RiserTimings {
  double gas_s = 0;      // gas predictor, projection, LES
  double push_s = 0;     // interpolation, drag, rotation, move, walls, inflow/outflow
  double sort_s = 0;     // DSMC counting sort of the parcels into cells and sub-cells
  double collide_s = 0;  // DSMC collisions
  double deposit_s = 0;  // drag reaction and solids fraction to the grid
  std::uint64_t steps = 0;
};

class RiserSimulation {
 public:
  explicit RiserSimulation(const CaseParams& params);

  // The next step: the gas solver's (CFL and viscous limits within the case's bounds, or the fixed
  // step) and, when adaptive, no parcel crossing more than cfl cells in one step.
  double NextDt() const;

  // One coupled step of length dt; throws DivergenceError naming what diverged, the step and time.
  void Step(double dt);

  double time_s() const { return time_s_; }
  std::uint64_t step() const { return step_; }
  double last_dt() const { return last_dt_; }
  const CaseParams& params() const { return params_; }
  const GasFields& fields() const { return fields_; }
  const Parcels& parcels() const { return parcels_; }
  const ParcelPush& push() const { return push_; }
  const DsmcCollisions& dsmc() const { return dsmc_; }
  const GasSolver& gas() const { return gas_; }
  const RiserTimings& timings() const { return timings_; }
  bool collisions_on() const { return params_.models.collisions != CollisionScheme::kNone; }

  // The whole restartable state under the prefix "sim/": a simulation built from the same case
  // and loaded from it continues with the same bits as the one that saved it.
  void Save(StateWriter& w) const;
  void Load(const StateReader& r);

 private:
  CaseParams params_;
  Grid grid_;
  GasFields fields_;
  Parcels parcels_;
  GasSolver gas_;
  ParcelPush push_;
  DsmcCollisions dsmc_;
  double time_s_ = 0;
  double last_dt_ = 0;
  std::uint64_t step_ = 0;
  RiserTimings timings_;
  std::vector<double> clear_gas_;  // eps_g = 1 for the gas solve without two-way coupling
};

// The grid of a case: walls in x and inlet/outlet in y for the riser, periodic for the box.
Grid GridOfCase(const CaseParams& params);

}  // namespace riser::solver
