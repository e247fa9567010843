// Eulerian fields shared by the gas phase and the parcels (Sec. 3.1, 3.4, 3.5 of the seed paper).
// Staggered (MAC) layout: u on x-faces, v on y-faces, scalars at cell centres.
#pragma once

#include <cstddef>
#include <vector>

#include "solver/grid.h"

namespace riser::solver {

struct GasFields {
  Grid grid;
  // x-face velocity [m/s]: face (i, j) at x = i dx, y = (j + 1/2) dy, i in [0, nx], index j (nx+1)
  // + i.
  std::vector<double> u;
  // y-face velocity [m/s]: face (i, j) at x = (i + 1/2) dx, y = j dy, j in [0, ny], index j nx + i.
  std::vector<double> v;
  std::vector<double> p;      // pressure at cell centres [Pa], row-major nx x ny
  std::vector<double> eps_g;  // void fraction at cell centres [-], Eq. (28)-(29)
  std::vector<double> mu_t;   // LES eddy viscosity at cell centres [Pa s], Eq. (11)
  // Interphase momentum source S_p-g of Eq. (10) at cell centres [N/m^3]: the sum of the drag on
  // the particles in the cell divided by the cell volume. The gas feels -S (Eq. 7).
  std::vector<double> drag_x;
  std::vector<double> drag_y;
  // Interphase momentum-exchange coefficient beta at cell centres [kg/(m^3 s)]: the sum of the
  // parcels' drag coefficients K (f_d = K (u_g - v)) per cell volume, deposited with the same
  // weights as drag_x/drag_y. The gas solver uses it to treat the drag on the gas point-implicitly.
  std::vector<double> drag_coeff;

  explicit GasFields(const Grid& g = Grid{})
      : grid(g),
        u(static_cast<std::size_t>(g.nx + 1) * g.ny, 0.0),
        v(static_cast<std::size_t>(g.nx) * (g.ny + 1), 0.0),
        p(g.cells(), 0.0),
        eps_g(g.cells(), 1.0),
        mu_t(g.cells(), 0.0),
        drag_x(g.cells(), 0.0),
        drag_y(g.cells(), 0.0),
        drag_coeff(g.cells(), 0.0) {}

  std::size_t u_index(int i, int j) const {
    return static_cast<std::size_t>(j) * (grid.nx + 1) + i;
  }
  std::size_t v_index(int i, int j) const { return static_cast<std::size_t>(j) * grid.nx + i; }
};

}  // namespace riser::solver
