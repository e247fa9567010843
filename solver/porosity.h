// Solids fraction of a cell from the real particles it holds, for the two readings of the 2D domain
// (CaseParams::depth_model):
//  - slab: the plane is a slab of depth D; eps_s = N_real (pi/6) d^3 / (dx dy D);
//  - monolayer, Eq. (28)-(29): the 2D area fraction a = N_real (pi/4) d^2 / (dx dy) of the particle
//    disks (1 - eps_g,2D), converted to 3D as eps_s,3D = (2 / sqrt(pi sqrt 3)) a^(3/2).
//    Check of Eq. (29): hexagonal 2D packing a = pi / (2 sqrt 3) gives pi / (3 sqrt 2) = 0.7405,
//    the densest 3D packing.
#pragma once

#include <cmath>
#include <numbers>

#include "solver/case_params.h"

namespace riser::solver {

// 2 / sqrt(pi sqrt(3)) of Eq. (29).
inline constexpr double kMonolayerTo3D = 0.8573827581049918;

// Eq. (29): 3D solids fraction from the 2D area fraction of the disks.
inline double SolidsFraction3DFromArea(double area_fraction_2d) {
  return kMonolayerTo3D * area_fraction_2d * std::sqrt(area_fraction_2d);
}

// Solids fraction of a cell of area dx dy holding n_real real particles of diameter d.
inline double SolidsFractionOfCell(double n_real, double cell_area_m2, double d, DepthModel model,
                                   double depth_m) {
  if (model == DepthModel::kSlab) {
    return n_real * (std::numbers::pi / 6.0) * d * d * d / (cell_area_m2 * depth_m);
  }
  return SolidsFraction3DFromArea(n_real * 0.25 * std::numbers::pi * d * d / cell_area_m2);
}

// Real-particle number density [1/m^3] that a solids fraction eps_s implies: eps_s / ((pi/6) d^3).
inline double NumberDensity(double eps_s, double d) {
  return eps_s / ((std::numbers::pi / 6.0) * d * d * d);
}

}  // namespace riser::solver
