// Parcel storage as a struct of arrays (docs/architecture.md, after AMReX StructOfArrays): each
// component is contiguous so that the per-parcel kernels vectorise and the cell sort permutes plain
// arrays. One parcel stands for CaseParams::real_per_parcel real particles of the same state.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace riser::solver {

// Capacity policy of the per-parcel arrays (the parcels and the sort's and collisions' arrays of
// one entry per parcel), whose length grows by a few parcels a step while a riser fills:
// std::vector doubles its capacity when it runs out, which leaves up to half of a large array
// unused. An array that must grow is given a quarter more than it needs (and at least
// kParcelArrayMinGrowth more), so that it holds at most about a quarter more than its largest
// length and reallocates once per quarter of growth, not every step.
inline constexpr std::size_t kParcelArrayMinGrowth = 64;

inline std::size_t GrownParcelCapacity(std::size_t n) {
  return n + (n / 4 > kParcelArrayMinGrowth ? n / 4 : kParcelArrayMinGrowth);
}

// Resizes a per-parcel array to n. An empty array is allocated to n exactly (a box of a fixed
// parcel count holds no slack); a non-empty one that is too small grows to GrownParcelCapacity.
template <class T>
void ResizeParcelArray(std::vector<T>& a, std::size_t n) {
  if (n > a.capacity()) a.reserve(a.empty() ? n : GrownParcelCapacity(n));
  a.resize(n);
}

// push_back with the capacity policy above.
template <class T>
void AppendToParcelArray(std::vector<T>& a, T value) {
  if (a.size() == a.capacity()) a.reserve(GrownParcelCapacity(a.size() + 1));
  a.push_back(value);
}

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

  // Appends a parcel; each array grows by the capacity policy of AppendToParcelArray (the arrays'
  // capacities may differ: the cell sort swaps storage between them and its buffer).
  void push_back(double px, double py, double pu, double pv, double pomega, std::uint64_t pid) {
    AppendToParcelArray(x, px);
    AppendToParcelArray(y, py);
    AppendToParcelArray(u, pu);
    AppendToParcelArray(v, pv);
    AppendToParcelArray(omega, pomega);
    AppendToParcelArray(id, pid);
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
