#include "solver/band_deposit.h"

#include <algorithm>

namespace riser::solver {

namespace {

// The node rows [lo, hi] that the cell-lattice stencils of py[k0..k1) touch (as StencilAt).
// Under every rule but kPeriodic the rows WeightsOnAxis picks, min(k0, k1) and max(k0, k1), never
// decrease with y, so the band is that of the lowest and the highest parcel: one min/max pass and
// two evaluations. Periodic wrapping, and a NaN among the positions, take the parcel-by-parcel
// scan.
void RowsTouched(const double* py, std::size_t k0, std::size_t k1, const LatticeAxis& a, int& lo,
                 int& hi) {
  lo = a.n;
  hi = -1;
  if (k1 <= k0) return;
  if (a.rule != EdgeRule::kPeriodic) {
    double y_min = py[k0], y_max = py[k0], nan = 0.0;
#pragma omp simd reduction(min : y_min) reduction(max : y_max) reduction(+ : nan)
    for (std::size_t k = k0; k < k1; ++k) {
      y_min = py[k] < y_min ? py[k] : y_min;
      y_max = py[k] > y_max ? py[k] : y_max;
      nan += py[k] != py[k] ? 1.0 : 0.0;
    }
    if (nan == 0.0) {
      const AxisWeights w_lo = WeightsOnAxis(y_min, a);
      const AxisWeights w_hi = WeightsOnAxis(y_max, a);
      lo = std::min(w_lo.k0, w_lo.k1);
      hi = std::max(w_hi.k0, w_hi.k1);
      return;
    }
  }
  for (std::size_t k = k0; k < k1; ++k) {
    const AxisWeights w = WeightsOnAxis(py[k], a);
    lo = std::min(lo, std::min(w.k0, w.k1));
    hi = std::max(hi, std::max(w.k0, w.k1));
  }
}

// Parcels whose cell stencils are computed together.
constexpr int kStencilBlock = 64;

// The cell stencils of a block of parcels: for those inside the interior nodes of both axes
// (interior[q] = 1) the first node and weights, where StencilAt gives InteriorWeights' nodes and
// weights; the others go through StencilAt.
struct CellStencils {
  alignas(32) int interior[kStencilBlock], node0[kStencilBlock];
  alignas(32) double w0[kStencilBlock], w1[kStencilBlock], w2[kStencilBlock], w3[kStencilBlock];
};

void InteriorCellStencils(const Lattice& cells, const double* px, const double* py,
                          std::size_t first, int nb, bool packets, CellStencils& cs) {
  if (!packets) {
    for (int q = 0; q < nb; ++q) cs.interior[q] = 0;
    return;
  }
  const double x_inv = cells.x.inv_h, x_off = cells.x.offset;
  const double y_inv = cells.y.inv_h, y_off = cells.y.offset;
  const double x_last = cells.x.n - 1, y_last = cells.y.n - 1;
  const int row = static_cast<int>(cells.stride);
#pragma omp simd
  for (int q = 0; q < nb; ++q) {
    double tx = px[first + q] * x_inv - x_off, ty = py[first + q] * y_inv - y_off;
    const bool in = (tx >= 0.0) & (tx < x_last) & (ty >= 0.0) & (ty < y_last);
    tx = in ? tx : 0.0;
    ty = in ? ty : 0.0;
    const int kx = static_cast<int>(tx), ky = static_cast<int>(ty);
    const double fx = tx - kx, fy = ty - ky, gx = 1.0 - fx, gy = 1.0 - fy;
    cs.interior[q] = in ? 1 : 0;
    cs.node0[q] = ky * row + kx;
    cs.w0[q] = gx * gy;
    cs.w1[q] = fx * gy;
    cs.w2[q] = gx * fy;
    cs.w3[q] = fx * fy;
  }
}

// Reverse Eq. (27) of `weight` at parcel k (slot q of cs) into the band `out` starting at field
// index `shift`.
inline void ScatterWeight(const Lattice& cells, const double* px, const double* py, std::size_t k,
                          int q, const CellStencils& cs, double weight, std::size_t shift,
                          double* out) {
  Stencil st;
  if (cs.interior[q]) {
    const std::size_t i0 = static_cast<std::size_t>(cs.node0[q]);
    const std::size_t s = cells.stride;
    st = {{i0, i0 + 1, i0 + s, i0 + s + 1}, {cs.w0[q], cs.w1[q], cs.w2[q], cs.w3[q]}};
  } else {
    st = StencilAt(px[k], py[k], cells);
  }
  for (std::size_t& i : st.idx) i -= shift;
  Scatter(st, weight, out);
}

}  // namespace

std::size_t DepositBands::Open(std::size_t chunk, const double* py, std::size_t k0, std::size_t k1,
                               const LatticeAxis& row_axis, std::size_t stride, int fields) {
  int lo = 0, hi = -1;
  RowsTouched(py, k0, k1, row_axis, lo, hi);
  Chunk& c = chunks_[chunk];
  c.row0 = lo;
  c.band = static_cast<std::size_t>(hi >= lo ? hi - lo + 1 : 0) * stride;
  c.values.assign(static_cast<std::size_t>(fields) * c.band, 0.0);
  return static_cast<std::size_t>(lo) * stride;
}

void DepositBands::AddTo(double* const* fields, int count, std::size_t stride) const {
  for (const Chunk& c : chunks_) {
    const std::size_t shift = static_cast<std::size_t>(c.row0) * stride;
    for (int q = 0; q < count; ++q) {
      double* dst = fields[q] + shift;
      const double* src = c.values.data() + q * c.band;
      for (std::size_t i = 0; i < c.band; ++i) dst[i] += src[i];
    }
  }
}

void DepositWeights(const Lattice& cells, const double* px, const double* py, std::size_t n,
                    double weight, bool packets, DepositBands& bands) {
  const std::size_t chunks = DepositChunkCount(n);
  bands.Resize(chunks);
  // Chunks two at a time, their parcels' scatters alternating: each chunk still adds its own
  // parcels into its own band in parcel order, but the two bands' chains of read-modify-writes
  // (successive parcels of a cell add to the same nodes) overlap (docs/performance.md).
  const std::ptrdiff_t pairs = static_cast<std::ptrdiff_t>((chunks + 1) / 2);
#pragma omp parallel for schedule(dynamic, 1) if (n > 2 * kDepositChunkParcels)
  for (std::ptrdiff_t pc = 0; pc < pairs; ++pc) {
    std::size_t c0[2], len[2] = {0, 0}, shift[2] = {0, 0};
    double* out[2] = {nullptr, nullptr};
    for (int h = 0; h < 2; ++h) {
      const std::size_t chunk = 2 * static_cast<std::size_t>(pc) + static_cast<std::size_t>(h);
      c0[h] = chunk * kDepositChunkParcels;
      if (chunk >= chunks) continue;
      const std::size_t c1 = std::min(n, c0[h] + kDepositChunkParcels);
      len[h] = c1 - c0[h];
      shift[h] = bands.Open(chunk, py, c0[h], c1, cells.y, cells.stride, 1);
      out[h] = bands.Field(chunk, 0);
    }
    CellStencils cs[2];
    for (std::size_t off = 0; off < std::max(len[0], len[1]); off += kStencilBlock) {
      int nb[2];
      for (int h = 0; h < 2; ++h) {
        nb[h] =
            off < len[h] ? static_cast<int>(std::min<std::size_t>(kStencilBlock, len[h] - off)) : 0;
        InteriorCellStencils(cells, px, py, c0[h] + off, nb[h], packets, cs[h]);
      }
      for (int q = 0; q < std::max(nb[0], nb[1]); ++q) {
        for (int h = 0; h < 2; ++h) {
          if (q < nb[h])
            ScatterWeight(cells, px, py, c0[h] + off + q, q, cs[h], weight, shift[h], out[h]);
        }
      }
    }
  }
}

}  // namespace riser::solver
