// Counting sort of parcels into cells and collision sub-cells (step 4 of docs/architecture.md).
// Each cell (i, j) of the grid is split into subcells_x x subcells_y sub-cells; the sort key of a
// parcel is cell * S + (row-major sub-cell within the cell), S = subcells_x * subcells_y, so that
// the sub-cells of a cell are contiguous in the sorted order and a cell is the union of its S
// sub-cell ranges. The sort is stable (parcels of one key keep their storage order) and computed
// with per-thread histograms over contiguous chunks, so the permutation is the same for any
// number of threads.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "solver/grid.h"
#include "solver/parcels.h"

namespace riser::solver {

// The buffers through which CellSort::ApplyToParcels permutes the parcel arrays two at a time
// (x and y, u and v, omega and id): two arrays' worth of doubles and one of ids, rather than a
// second copy of every array. Each buffer swaps storage with the array permuted into it, so it
// then holds that array's old values, which nothing reads: between two ApplyToParcels the buffers
// are free scratch of the parcel count for their owner.
struct PermuteBuffers {
  std::vector<double> first;       // x, u, omega
  std::vector<double> second;      // y, v
  std::vector<std::uint64_t> ids;  // id
};

class CellSort {
 public:
  // Parcel count from which Sort runs its histogram pass on all OpenMP threads.
  static constexpr std::size_t kParallelSortMinParcels = 16384;

  CellSort() = default;
  CellSort(const Grid& grid, int subcells_x, int subcells_y);

  // Sorts n parcels at (x, y) by key; positions outside the domain go to the nearest edge cell.
  // Throws std::length_error for n of 2^32 or more (order() holds 32-bit parcel indices).
  void Sort(const double* x, const double* y, std::size_t n);
  void Sort(const Parcels& p) { Sort(p.x.data(), p.y.data(), p.size()); }

  // Applies the permutation to the parcel arrays (slot s takes parcel order()[s]) and resets
  // order() to the identity, so that afterwards sorted slot s is parcel s. The arrays are
  // permuted into the buffers (PermuteBuffers), which then swap storage with them.
  void ApplyToParcels(Parcels& p, PermuteBuffers& buffers);

  // Sorted slot -> parcel index (identity after ApplyToParcels).
  const std::vector<std::uint32_t>& order() const { return order_; }
  bool order_is_identity() const { return identity_; }

  int subcells_per_cell() const { return subcells_per_cell_; }
  std::size_t cells() const { return cells_; }
  // Sorted slots [cell_begin(c), cell_end(c)) hold the parcels of cell c.
  std::size_t cell_begin(std::size_t c) const { return offsets_[c * subcells_per_cell_]; }
  std::size_t cell_end(std::size_t c) const { return offsets_[(c + 1) * subcells_per_cell_]; }
  // Sorted slots of sub-cell k (global key c * S + local) are [offsets()[k], offsets()[k + 1]).
  const std::vector<std::size_t>& offsets() const { return offsets_; }

  // Sort key of a position (exposed for tests).
  std::uint32_t Key(double x, double y) const;

 private:
  Grid grid_;
  int sx_ = 1;                        // sub-cells per cell in x
  int sy_ = 1;                        // sub-cells per cell in y
  int subcells_per_cell_ = 1;         // S = sx * sy
  std::size_t cells_ = 0;             // nx * ny
  std::size_t keys_ = 0;              // cells * S
  std::vector<std::uint32_t> key_;    // per parcel (storage order): its sort key
  std::vector<std::size_t> offsets_;  // keys + 1 prefix offsets into the sorted order
  std::vector<std::size_t> hist_;     // threads x keys counts, then running write positions
  std::vector<std::uint32_t> order_;  // sorted slot -> parcel index
  bool identity_ = false;             // order_ is the identity
};

}  // namespace riser::solver
