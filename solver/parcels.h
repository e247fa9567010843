// Parcel storage as a struct of arrays (docs/architecture.md, after AMReX StructOfArrays): each
// component is contiguous so that the per-parcel kernels vectorise and the cell sort permutes plain
// arrays. One parcel stands for CaseParams::real_per_parcel real particles of the same state.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace riser::solver {

struct Parcels {
  std::vector<double> x;          // lateral position [m], 0 <= x <= width
  std::vector<double> y;          // height [m], 0 <= y <= height
  std::vector<double> u;          // lateral velocity [m/s]
  std::vector<double> v;          // vertical velocity [m/s]
  std::vector<double> omega;      // angular velocity about the normal to the plane [rad/s]
  std::vector<std::uint64_t> id;  // unique, never reused within a run; keys the random streams

  std::size_t size() const { return x.size(); }

  void reserve(std::size_t n) {
    x.reserve(n);
    y.reserve(n);
    u.reserve(n);
    v.reserve(n);
    omega.reserve(n);
    id.reserve(n);
  }

  void push_back(double px, double py, double pu, double pv, double pomega, std::uint64_t pid) {
    x.push_back(px);
    y.push_back(py);
    u.push_back(pu);
    v.push_back(pv);
    omega.push_back(pomega);
    id.push_back(pid);
  }

  // Removes parcel k by moving the last parcel into its slot (O(1); order changes
  // deterministically).
  void swap_remove(std::size_t k) {
    const std::size_t last = size() - 1;
    if (k != last) {
      x[k] = x[last];
      y[k] = y[last];
      u[k] = u[last];
      v[k] = v[last];
      omega[k] = omega[last];
      id[k] = id[last];
    }
    x.pop_back();
    y.pop_back();
    u.pop_back();
    v.pop_back();
    omega.pop_back();
    id.pop_back();
  }
};

}  // namespace riser::solver
