// Grid mapping, Eq. (27) of the seed paper: area weighting between a parcel and the four lattice
// nodes around it, for gathering gas quantities to parcels and for scattering parcel quantities
// back to the grid.
//
// Eq. (27) with l_x, l_y the parcel's offsets from node (i, j) is the bilinear rule
//   Q = [(dx - l_x)(dy - l_y) Q_ij + l_x (dy - l_y) Q_i+1,j + l_x l_y Q_i+1,j+1
//        + (dx - l_x) l_y Q_i,j+1] / (dx dy)
// (the printed a_{i,jj} and a_{ii,jj} are swapped relative to this reading; the weights of the
// node diagonally opposite to the parcel's corner must be the smallest). A lattice is a set of
// nodes at x = (k + offset) h, k = 0..n-1, per axis. The staggered fields live on three lattices:
//   x-faces (u, dp/dx):   x offset 0,   nx + 1 nodes;  y offset 1/2, ny nodes
//   y-faces (v, dp/dy):   x offset 1/2, nx nodes;      y offset 0,   ny + 1 nodes
//   cell centres (eps_g, drag, solids): offset 1/2 on both axes.
// Near a boundary a parcel may lie between the outermost node and the boundary (a half-cell
// strip); the axis rule then decides what the "four surrounding nodes" are:
//   kExtrapolate: the two outermost nodes, weights extended linearly (exact for linear fields;
//                 weights in [-1/2, 3/2], used for gathering only);
//   kNoSlipGhost: a ghost node beyond the boundary holding minus the outermost value, so the
//                 gathered value is zero at the boundary (the no-slip tangential gas velocity at a
//                 wall, as the MAC gas solver's ghost cells impose it);
//   kFold:        the ghost node's weight is folded into the outermost node (constant beyond the
//                 last node; weights stay in [0, 1] and sum to 1, so scattering conserves totals);
//   kPeriodic:    indices wrap.
#pragma once

#include <cmath>
#include <cstddef>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace riser::solver {

enum class EdgeRule { kExtrapolate, kNoSlipGhost, kFold, kPeriodic };

// One axis of a lattice.
struct LatticeAxis {
  LatticeAxis() = default;
  LatticeAxis(double h_, double offset_, int n_, EdgeRule rule_)
      : h(h_), inv_h(1.0 / h_), offset(offset_), n(n_), rule(rule_) {}
  double h = 1;       // node spacing [m]
  double inv_h = 1;   // 1 / h: node units by a multiplication (four per gather stencil)
  double offset = 0;  // first node at offset * h [m]
  int n = 1;          // node count
  EdgeRule rule = EdgeRule::kExtrapolate;
};

// Two nodes and their weights along one axis.
struct AxisWeights {
  int k0 = 0;
  int k1 = 0;
  double w0 = 1;
  double w1 = 0;
};

// floor(t) as an int for t already clamped to a small range (std::floor is a libm call without
// SSE4.1, and this runs four times per parcel and step).
inline int FloorToInt(double t) {
  const int k = static_cast<int>(t);
  return k - (t < static_cast<double>(k) ? 1 : 0);
}

// Position of coordinate s [m] in node units of axis a (node k at t = k).
inline double NodeUnits(double s, const LatticeAxis& a) { return s * a.inv_h - a.offset; }

// Nodes k and k + 1 with weights 1 - f and f.
inline AxisWeights Between(int k, double f) { return {k, k + 1, 1.0 - f, f}; }

// The weights between two interior nodes, t in [0, n - 1): nodes floor(t) and floor(t) + 1 with
// weights 1 - f and f, f = t - floor(t). Every edge rule gives exactly these there (the rules
// differ only in the half-cell strips and beyond), so lattice axes of one spacing, offset and node
// count share them. Returns false, leaving w alone, outside that range (and for a NaN or n = 1).
inline bool InteriorWeights(double t, int n, AxisWeights& w) {
  if (!(t >= 0.0 && t < static_cast<double>(n - 1))) return false;
  const int k = static_cast<int>(t);  // t >= 0: truncation is floor
  w = Between(k, t - k);
  return true;
}

// Linear weights along one axis for coordinate s [m], by the axis' edge rule.
inline AxisWeights WeightsOnAxis(double s, const LatticeAxis& a) {
  if (a.n == 1) return {0, 0, 1.0, 0.0};
  const double t_raw = NodeUnits(s, a);
  AxisWeights w;
  if (InteriorWeights(t_raw, a.n, w)) return w;  // the common case, the same for every rule
  if (a.rule == EdgeRule::kPeriodic) {
    // One wrap suffices for parcels inside [0, n h] (offset <= 1/2); further images by fmod.
    double t = t_raw;
    if (t < 0.0 || t >= a.n) {
      t = std::fmod(t, static_cast<double>(a.n));
      if (t < 0.0) t += a.n;
      if (!(t < a.n)) t = 0.0;  // rounding onto n, or a NaN
    }
    const int k = FloorToInt(t);
    const double f = t - k;
    w.k0 = k >= a.n ? a.n - 1 : k;
    w.k1 = w.k0 + 1 == a.n ? 0 : w.k0 + 1;
    w.w0 = 1.0 - f;
    w.w1 = f;
    return w;
  }
  // Position in node units, clamped so that the int conversion is safe for any input (a NaN
  // becomes the lower bound; the driver reports non-finite parcels separately).
  const double hi = static_cast<double>(a.n) + 1.0;
  const double t = !(t_raw >= -2.0) ? -2.0 : (t_raw > hi ? hi : t_raw);  // NaN -> -2
  if (a.rule == EdgeRule::kExtrapolate) {
    int k = FloorToInt(t);
    k = k < 0 ? 0 : (k > a.n - 2 ? a.n - 2 : k);
    return Between(k, t - k);
  }
  // kFold and kNoSlipGhost: the stencil may reach one ghost node at k = -1 or k = n.
  int k = FloorToInt(t);
  k = k < -1 ? -1 : (k > a.n - 1 ? a.n - 1 : k);
  const double f_raw = t - k;
  const double f = f_raw < 0.0 ? 0.0 : (f_raw > 1.0 ? 1.0 : f_raw);
  w.w0 = 1.0 - f;
  w.w1 = f;
  if (k < 0) {
    w.k0 = 0;
    w.k1 = 0;
    if (a.rule == EdgeRule::kNoSlipGhost) w.w0 = -w.w0;
  } else if (k >= a.n - 1) {
    w.k0 = a.n - 1;
    w.k1 = a.n - 1;
    if (a.rule == EdgeRule::kNoSlipGhost) w.w1 = -w.w1;
  } else {
    w.k0 = k;
    w.k1 = k + 1;
  }
  return w;
}

// A 2D lattice with row-major storage, stride = nodes per row (x fastest).
struct Lattice {
  LatticeAxis x;
  LatticeAxis y;
  std::size_t stride = 1;  // index distance between rows (may exceed x.n, e.g. periodic x-faces)
};

// The four nodes and Eq. (27) weights of one parcel on one lattice.
struct Stencil {
  std::size_t idx[4];  // (k0, j0), (k1, j0), (k0, j1), (k1, j1)
  double w[4];         // weights summing to 1 (kNoSlipGhost: to less near the wall)
};

// Eq. (27): the stencil of the axis weights ax, ay on a lattice with the given row stride.
inline Stencil StencilOf(const AxisWeights& ax, const AxisWeights& ay, std::size_t stride) {
  Stencil s;
  const std::size_t r0 = static_cast<std::size_t>(ay.k0) * stride;
  const std::size_t r1 = static_cast<std::size_t>(ay.k1) * stride;
  s.idx[0] = r0 + ax.k0;
  s.idx[1] = r0 + ax.k1;
  s.idx[2] = r1 + ax.k0;
  s.idx[3] = r1 + ax.k1;
  s.w[0] = ax.w0 * ay.w0;
  s.w[1] = ax.w1 * ay.w0;
  s.w[2] = ax.w0 * ay.w1;
  s.w[3] = ax.w1 * ay.w1;
  return s;
}

// Eq. (27): the stencil of a parcel at (px, py) on lattice L.
inline Stencil StencilAt(double px, double py, const Lattice& L) {
  return StencilOf(WeightsOnAxis(px, L.x), WeightsOnAxis(py, L.y), L.stride);
}

// Eq. (27) gather of a nodal field q at a stencil.
inline double Gather(const Stencil& s, const double* q) {
  return s.w[0] * q[s.idx[0]] + s.w[1] * q[s.idx[1]] + s.w[2] * q[s.idx[2]] + s.w[3] * q[s.idx[3]];
}

// Reverse of Eq. (27): adds value * weight to the four nodes, always in the same node order.
inline void Scatter(const Stencil& s, double value, double* q) {
  q[s.idx[0]] += s.w[0] * value;
  q[s.idx[1]] += s.w[1] * value;
  q[s.idx[2]] += s.w[2] * value;
  q[s.idx[3]] += s.w[3] * value;
}

// Scatter at a stencil between interior nodes with first node i0 (nodes i0, i0 + 1, i0 + row,
// i0 + row + 1, four distinct nodes): Scatter's products and sums, node by node, so the same bits,
// with the two nodes of a row in one 16-byte operation (SSE2, every x86-64 CPU has it).
inline void ScatterInterior(double* q, std::size_t i0, std::size_t row, double w0, double w1,
                            double w2, double w3, double value) {
  double* r0 = q + i0;
  double* r1 = r0 + row;
#if defined(__SSE2__)
  const __m128d v = _mm_set1_pd(value);
  _mm_storeu_pd(r0, _mm_add_pd(_mm_loadu_pd(r0), _mm_mul_pd(_mm_set_pd(w1, w0), v)));
  _mm_storeu_pd(r1, _mm_add_pd(_mm_loadu_pd(r1), _mm_mul_pd(_mm_set_pd(w3, w2), v)));
#else
  r0[0] += w0 * value;
  r0[1] += w1 * value;
  r1[0] += w2 * value;
  r1[1] += w3 * value;
#endif
}

}  // namespace riser::solver
