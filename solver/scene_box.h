// Scene box_cooling: a periodic box without gas (width x height, nx x ny cells, slab or monolayer
// depth from CaseParams), parcels placed uniformly at the solids fraction box_eps_s with
// Maxwellian in-plane velocities of granular temperature box_theta, free flight with periodic
// wrap plus DSMC collisions. Records the granular temperature and the cumulative collisions
// against time: the homogeneous cooling state, whose temperature follows Haff's law.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "solver/case_params.h"
#include "solver/collision_dsmc.h"
#include "solver/grid.h"
#include "solver/parcels.h"

namespace riser::solver {

// Periodic grid of the box scene.
Grid BoxGrid(const CaseParams& params);

// Parcels that give box_eps_s over the whole box (slab: eps_s V / (n_rpp pi d^3 / 6); monolayer:
// Eq. 29 inverted), rounded to the nearest integer.
std::size_t BoxParcelCount(const CaseParams& params);

// Solids fraction that M parcels give over the whole box.
double BoxSolidsFraction(const CaseParams& params, std::size_t parcels);

// Initial state (RngPurpose::kInitialState keyed by parcel id): uniform positions, Gaussian
// velocities; the mean velocity is then removed and the velocities scaled so that the granular
// temperature is exactly box_theta; spin zero. Ids 0 .. M-1.
Parcels InitBoxParcels(const CaseParams& params);

// Granular temperature per in-plane component about the mean velocity,
// theta = sum((u - <u>)^2 + (v - <v>)^2) / (2 M) [m^2/s^2].
double GranularTemperature(const Parcels& p);

// Rotational temperature I <w^2> / m = inertia_factor d^2 <w^2> [m^2/s^2] (one spin component).
double RotationalTemperature(const Parcels& p, double d_p, double inertia_factor);

// Free flight over dt_s with periodic wrap into [0, width) x [0, height).
void FreeFlightPeriodic(Parcels& p, const Grid& grid, double dt_s);

struct BoxCoolingSample {
  double time_s = 0;                       // after the step [s]
  double theta = 0;                        // translational granular temperature [m^2/s^2]
  double theta_rot = 0;                    // rotational temperature [m^2/s^2]
  std::uint64_t parcel_collisions = 0;     // cumulative parcel velocity updates by collisions
  std::uint64_t collision_events = 0;      // cumulative collision events
  std::uint64_t subcycled_cell_steps = 0;  // cumulative
  double max_guard_probability = 0;        // largest bound on P_i of any (sub-)step so far
};

// The box scene as a stepper (the bench and the tests drive it step by step).
// Wall time spent in each part of BoxCooling::Step, summed over steps [s].
struct BoxTimings {
  double move_s = 0;     // free flight with the periodic wrap
  double sort_s = 0;     // DSMC counting sort (and permutation) of the parcels
  double collide_s = 0;  // DSMC collisions
};

class BoxCooling {
 public:
  explicit BoxCooling(const CaseParams& params, DsmcSettings settings = {});

  // One step: free flight, then sort + collisions (docs/architecture.md order).
  void Step(double dt_s);
  BoxCoolingSample Sample() const;

  const Parcels& parcels() const { return parcels_; }
  Parcels& parcels() { return parcels_; }
  const Grid& grid() const { return grid_; }
  const DsmcCollisions& dsmc() const { return dsmc_; }
  double time_s() const { return time_s_; }
  std::uint64_t step() const { return step_; }
  const BoxTimings& timings() const { return timings_; }

 private:
  CaseParams params_;
  DsmcSettings settings_;
  Grid grid_;
  Parcels parcels_;
  DsmcCollisions dsmc_;
  double time_s_ = 0;
  std::uint64_t step_ = 0;
  BoxTimings timings_;
};

// Runs steps of dt_s and returns the samples at t = 0 and after every sample_every steps.
std::vector<BoxCoolingSample> RunBoxCooling(const CaseParams& params, double dt_s, int steps,
                                            int sample_every = 1, DsmcSettings settings = {});

}  // namespace riser::solver
