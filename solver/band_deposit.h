// The deterministic band deposit of ParcelPush: reverse Eq. (27) of per-parcel values to the
// cell-centre fields, in fixed chunks of kDepositChunkParcels parcels. Each chunk scatters, in
// parcel order, into a private band of the cell rows its parcels touch (threads take whole
// chunks), and the bands are then added to the fields one chunk after the other. Every sum
// therefore has the same order, hence the same bits, for any thread count; with one chunk it is
// the serial parcel-order sum (docs/determinism.md). After the DSMC sort the parcels are in cell
// order, so a chunk's band is a few rows and the merge costs little.
#pragma once

#include <cstddef>
#include <vector>

#include "solver/interpolation.h"
#include "solver/parcel_block.h"

namespace riser::solver {

// Parcels per deposit chunk: a fixed number, never derived from the thread count.
inline constexpr std::size_t kDepositChunkParcels = 8192;

// The chunks of parcels [0, n).
inline std::size_t DepositChunkCount(std::size_t n) {
  return (n + kDepositChunkParcels - 1) / kDepositChunkParcels;
}

// One band of cell rows per chunk, for one or more fields.
class DepositBands {
 public:
  void Resize(std::size_t chunks) { chunks_.resize(chunks); }
  std::size_t size() const { return chunks_.size(); }
  // Sizes chunk `chunk` for `fields` fields over the cell rows that the stencils of py[k0..k1) on
  // the row axis touch, and zeroes it. Returns the field index of the band's first value
  // (subtract it from a stencil's indices to scatter into the band).
  std::size_t Open(std::size_t chunk, const double* py, std::size_t k0, std::size_t k1,
                   const LatticeAxis& row_axis, std::size_t stride, int fields);
  // Field q of chunk `chunk`'s band.
  double* Field(std::size_t chunk, int q) {
    return chunks_[chunk].values.data() + q * chunks_[chunk].band;
  }
  // Adds every chunk's bands to the `count` fields, in chunk order.
  void AddTo(double* const* fields, int count, std::size_t stride) const;

 private:
  struct Chunk {
    int row0 = 0;                // first cell row of the band
    std::size_t band = 0;        // values per field: rows * stride
    std::vector<double> values;  // the fields' bands, back to back
  };
  std::vector<Chunk> chunks_;
};

// Reverse Eq. (27) of `count` values at slot q's cell stencil (ParcelBlock::interior,
// cell_node0, cell_w*, cell_stencil) into the bands band[0..count) whose first value is field
// index `shift`, on cells of row stride `stride`.
inline void ScatterSlot(const ParcelBlock& b, int q, const double* values, int count,
                        double* const* band, std::size_t shift, std::size_t stride) {
  if (b.interior[q]) {
    const std::size_t i0 = static_cast<std::size_t>(b.cell_node0[q]) - shift;
    for (int f = 0; f < count; ++f) {
      ScatterInterior(band[f], i0, stride, b.cell_w0[q], b.cell_w1[q], b.cell_w2[q], b.cell_w3[q],
                      values[f]);
    }
  } else {
    Stencil sc = b.cell_stencil[q];
    for (std::size_t& i : sc.idx) i -= shift;
    for (int f = 0; f < count; ++f) Scatter(sc, values[f], band[f]);
  }
}

// Reverse Eq. (27) of `weight` for each parcel (px[k], py[k]), k in [0, n), on `cells`, into one
// band per chunk of `bands` (opened here). `packets`: the stencils of parcels inside the interior
// nodes of both axes in packets (the same nodes and weights as StencilAt, so the same bits).
void DepositWeights(const Lattice& cells, const double* px, const double* py, std::size_t n,
                    double weight, bool packets, DepositBands& bands);

}  // namespace riser::solver
