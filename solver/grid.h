// Uniform 2D Cartesian grid over the riser cross-section (x lateral, y vertical, y up).
// Cell (i, j) spans [i dx, (i+1) dx] x [j dy, (j+1) dy]; cells are stored row-major, i fastest.
#pragma once

#include <cstddef>

namespace riser::solver {

struct Grid {
  int nx = 0;               // cells across the width (x)
  int ny = 0;               // cells along the height (y)
  double width_m = 0;       // domain extent in x [m]
  double height_m = 0;      // domain extent in y [m]
  bool periodic_x = false;  // true for the periodic box scene
  bool periodic_y = false;  // true for the periodic box scene

  double dx() const { return width_m / nx; }   // cell width [m]
  double dy() const { return height_m / ny; }  // cell height [m]
  std::size_t cells() const { return static_cast<std::size_t>(nx) * ny; }
  std::size_t cell(int i, int j) const {  // row-major index of cell (i, j)
    return static_cast<std::size_t>(j) * nx + i;
  }
  double xc(int i) const { return (i + 0.5) * dx(); }  // x of cell centre i [m]
  double yc(int j) const { return (j + 0.5) * dy(); }  // y of cell centre j [m]
};

}  // namespace riser::solver
