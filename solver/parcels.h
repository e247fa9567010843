// Parcel storage as a struct of arrays (STYLE.md, after AMReX StructOfArrays): each component is
// contiguous so that the per-parcel kernels vectorise and the cell sort permutes plain arrays.
// One parcel stands for CaseParams::real_per_parcel real particles of the same state.
#pragma once

#include <cstddef>
#include <cstdint>
#include <utility>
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

  // Reorders all components by perm: new slot s takes old parcel perm[s] (used by the cell sort).
  void permute(const std::vector<std::size_t>& perm, Parcels& scratch) {
    const std::size_t n = size();
    scratch.x.resize(n);
    scratch.y.resize(n);
    scratch.u.resize(n);
    scratch.v.resize(n);
    scratch.omega.resize(n);
    scratch.id.resize(n);
    for (std::size_t s = 0; s < n; ++s) {
      const std::size_t k = perm[s];
      scratch.x[s] = x[k];
      scratch.y[s] = y[k];
      scratch.u[s] = u[k];
      scratch.v[s] = v[k];
      scratch.omega[s] = omega[k];
      scratch.id[s] = id[k];
    }
    std::swap(x, scratch.x);
    std::swap(y, scratch.y);
    std::swap(u, scratch.u);
    std::swap(v, scratch.v);
    std::swap(omega, scratch.omega);
    std::swap(id, scratch.id);
  }
};

}  // namespace riser::solver
