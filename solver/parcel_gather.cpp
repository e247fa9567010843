#include "solver/parcel_gather.h"

#if defined(__AVX2__)
#include <immintrin.h>
#endif

namespace riser::solver {

namespace {

// The interior-node constants of the vector backends: node units (NodeUnits) and the last
// interior node per axis, the row strides as int.
struct InteriorAxes {
  double ux_inv, ux_off, uy_inv, uy_off, vx_inv, vx_off, vy_inv, vy_off;
  double ux_last, uy_last, vx_last, vy_last;
  int u_row, v_row, cell_row;
};

InteriorAxes InteriorAxesOf(const GatherFields& g) {
  return {g.u_faces.x.inv_h,
          g.u_faces.x.offset,
          g.u_faces.y.inv_h,
          g.u_faces.y.offset,
          g.v_faces.x.inv_h,
          g.v_faces.x.offset,
          g.v_faces.y.inv_h,
          g.v_faces.y.offset,
          static_cast<double>(g.u_faces.x.n - 1),
          static_cast<double>(g.u_faces.y.n - 1),
          static_cast<double>(g.v_faces.x.n - 1),
          static_cast<double>(g.v_faces.y.n - 1),
          static_cast<int>(g.u_faces.stride),
          static_cast<int>(g.v_faces.stride),
          static_cast<int>(g.cells.stride)};
}

// Eq. (27) gather of q at the stencil of first node i0 and weights w0..w3 between interior nodes
// (nodes i0, i0 + 1, i0 + row, i0 + row + 1): Gather's products and sum in Gather's order.
inline double GatherInterior(const double* q, int i0, int row, double w0, double w1, double w2,
                             double w3) {
  return w0 * q[i0] + w1 * q[i0 + 1] + w2 * q[i0 + row] + w3 * q[i0 + row + 1];
}

// The kSimd backend. Parcels outside the interior nodes are clamped to node 0 (their values are
// overwritten by GatherParcel).
void GatherBlockSimd(const GatherFields& g, const ParcelState& p, std::size_t first, int nb,
                     ParcelBlock& b) {
  const InteriorAxes a = InteriorAxesOf(g);
#pragma omp simd
  for (int q = 0; q < nb; ++q) {
    const std::size_t k = first + q;
    const double x = p.x[k];
    const double y = p.y[k];
    double tux = x * a.ux_inv - a.ux_off, tuy = y * a.uy_inv - a.uy_off;  // NodeUnits
    double tvx = x * a.vx_inv - a.vx_off, tvy = y * a.vy_inv - a.vy_off;
    // & rather than &&: no branches, so the loop vectorises.
    const bool ok = (tux >= 0.0) & (tux < a.ux_last) & (tuy >= 0.0) & (tuy < a.uy_last) &
                    (tvx >= 0.0) & (tvx < a.vx_last) & (tvy >= 0.0) & (tvy < a.vy_last);
    tux = ok ? tux : 0.0;
    tuy = ok ? tuy : 0.0;
    tvx = ok ? tvx : 0.0;
    tvy = ok ? tvy : 0.0;
    const int kux = static_cast<int>(tux), kuy = static_cast<int>(tuy);
    const int kvx = static_cast<int>(tvx), kvy = static_cast<int>(tvy);
    const double fux = tux - kux, fuy = tuy - kuy, fvx = tvx - kvx, fvy = tvy - kvy;
    const double gux = 1.0 - fux, guy = 1.0 - fuy, gvx = 1.0 - fvx, gvy = 1.0 - fvy;
    // x-faces: x nodes of u, y nodes of u (u, dp/dx).
    const int iu = kuy * a.u_row + kux;
    const double su0 = gux * guy, su1 = fux * guy, su2 = gux * fuy, su3 = fux * fuy;
    const double ug = GatherInterior(g.gas_u, iu, a.u_row, su0, su1, su2, su3);
    const double gx = GatherInterior(g.dpdx, iu, a.u_row, su0, su1, su2, su3);
    // y-faces: x nodes of v, y nodes of v (v, dp/dy: the same stencil).
    const int iv = kvy * a.v_row + kvx;
    const double sv0 = gvx * gvy, sv1 = fvx * gvy, sv2 = gvx * fvy, sv3 = fvx * fvy;
    const double vg = GatherInterior(g.gas_v, iv, a.v_row, sv0, sv1, sv2, sv3);
    const double gy = GatherInterior(g.dpdy, iv, a.v_row, sv0, sv1, sv2, sv3);
    // Cells: x nodes of v, y nodes of u (eps_g; the drag scatter).
    const int ic = kuy * a.cell_row + kvx;
    const double sc0 = gvx * guy, sc1 = fvx * guy, sc2 = gvx * fuy, sc3 = fvx * fuy;
    const double eps_raw = GatherInterior(g.eps_g, ic, a.cell_row, sc0, sc1, sc2, sc3);
    b.interior[q] = ok ? 1 : 0;
    b.cell_node0[q] = ic;
    b.cell_w0[q] = sc0;
    b.cell_w1[q] = sc1;
    b.cell_w2[q] = sc2;
    b.cell_w3[q] = sc3;
    b.gas_u[q] = ug;
    b.gas_v[q] = vg;
    b.accel_x[q] = -gx * g.inv_rho_s;
    b.accel_y[q] = -gy * g.inv_rho_s - g.gravity_net;
    b.eps_g[q] = eps_raw < g.eps_g_min ? g.eps_g_min : (eps_raw > 1.0 ? 1.0 : eps_raw);
    const double wx = ug - p.u[k], wy = vg - p.v[k];
    b.slip_sq[q] = wx * wx + wy * wy;
  }
}

#if defined(__AVX2__)
// GatherInterior for four parcels with first nodes i[0..3]: each parcel's node pairs (q[i],
// q[i + 1]) and (q[i + row], q[i + row + 1]) by one 16-byte load each, transposed into the four
// node vectors, then GatherInterior's products and sum in its order, lane by lane (intrinsics are
// never fused into FMAs).
inline __m256d GatherInterior4(const double* q, const int* i, int row, __m256d w0, __m256d w1,
                               __m256d w2, __m256d w3) {
  const auto pairs = [q](int a, int b) {  // (q[a], q[a + 1], q[b], q[b + 1])
    return _mm256_insertf128_pd(_mm256_castpd128_pd256(_mm_loadu_pd(q + a)), _mm_loadu_pd(q + b),
                                1);
  };
  const __m256d r02 = pairs(i[0], i[2]), r13 = pairs(i[1], i[3]);
  const __m256d s02 = pairs(i[0] + row, i[2] + row), s13 = pairs(i[1] + row, i[3] + row);
  const __m256d n0 = _mm256_unpacklo_pd(r02, r13), n1 = _mm256_unpackhi_pd(r02, r13);
  const __m256d n2 = _mm256_unpacklo_pd(s02, s13), n3 = _mm256_unpackhi_pd(s02, s13);
  __m256d sum = _mm256_add_pd(_mm256_mul_pd(w0, n0), _mm256_mul_pd(w1, n1));
  sum = _mm256_add_pd(sum, _mm256_mul_pd(w2, n2));
  return _mm256_add_pd(sum, _mm256_mul_pd(w3, n3));
}

// An axis of the four parcels in node units, and its interior test.
inline __m256d Units4(__m256d s, double inv, double off) {  // NodeUnits
  return _mm256_sub_pd(_mm256_mul_pd(s, _mm256_set1_pd(inv)), _mm256_set1_pd(off));
}
inline __m256d Inside4(__m256d t, double last) {
  return _mm256_and_pd(_mm256_cmp_pd(t, _mm256_setzero_pd(), _CMP_GE_OQ),
                       _mm256_cmp_pd(t, _mm256_set1_pd(last), _CMP_LT_OQ));
}
inline __m128i FirstNode4(__m128i ky, int row, __m128i kx) {
  return _mm_add_epi32(_mm_mullo_epi32(ky, _mm_set1_epi32(row)), kx);
}

// Interpolation weights of four parcels along one axis in node units t (clamped): the fractions
// f = t - trunc(t), their complements g = 1 - f, and trunc(t).
struct Axis4 {
  __m128i k;
  __m256d f, g;
};
inline Axis4 Between4(__m256d t) {
  const __m128i k = _mm256_cvttpd_epi32(t);
  const __m256d f = _mm256_sub_pd(t, _mm256_cvtepi32_pd(k));
  return {k, f, _mm256_sub_pd(_mm256_set1_pd(1.0), f)};
}

// The kSimd loop for the four parcels from slot q (x, y, u, v: their state), lane by lane.
void GatherFour(const GatherFields& g, const InteriorAxes& a, const double* const s[4], int q,
                ParcelBlock& b) {
  const __m256d one = _mm256_set1_pd(1.0), neg = _mm256_set1_pd(-0.0);
  const __m256d x = _mm256_loadu_pd(s[0]);
  const __m256d y = _mm256_loadu_pd(s[1]);
  __m256d tux = Units4(x, a.ux_inv, a.ux_off), tuy = Units4(y, a.uy_inv, a.uy_off);
  __m256d tvx = Units4(x, a.vx_inv, a.vx_off), tvy = Units4(y, a.vy_inv, a.vy_off);
  const __m256d ok = _mm256_and_pd(_mm256_and_pd(Inside4(tux, a.ux_last), Inside4(tuy, a.uy_last)),
                                   _mm256_and_pd(Inside4(tvx, a.vx_last), Inside4(tvy, a.vy_last)));
  const Axis4 ux = Between4(_mm256_and_pd(ok, tux)), uy = Between4(_mm256_and_pd(ok, tuy));
  const Axis4 vx = Between4(_mm256_and_pd(ok, tvx)), vy = Between4(_mm256_and_pd(ok, tvy));
  alignas(16) int iu[4], iv[4];
  _mm_store_si128(reinterpret_cast<__m128i*>(iu), FirstNode4(uy.k, a.u_row, ux.k));
  _mm_store_si128(reinterpret_cast<__m128i*>(iv), FirstNode4(vy.k, a.v_row, vx.k));
  _mm_store_si128(reinterpret_cast<__m128i*>(b.cell_node0 + q), FirstNode4(uy.k, a.cell_row, vx.k));
  // x-faces: x nodes of u, y nodes of u (u, dp/dx).
  const __m256d su0 = _mm256_mul_pd(ux.g, uy.g), su1 = _mm256_mul_pd(ux.f, uy.g);
  const __m256d su2 = _mm256_mul_pd(ux.g, uy.f), su3 = _mm256_mul_pd(ux.f, uy.f);
  const __m256d ug = GatherInterior4(g.gas_u, iu, a.u_row, su0, su1, su2, su3);
  const __m256d gx = GatherInterior4(g.dpdx, iu, a.u_row, su0, su1, su2, su3);
  // y-faces: x nodes of v, y nodes of v (v, dp/dy: the same stencil).
  const __m256d sv0 = _mm256_mul_pd(vx.g, vy.g), sv1 = _mm256_mul_pd(vx.f, vy.g);
  const __m256d sv2 = _mm256_mul_pd(vx.g, vy.f), sv3 = _mm256_mul_pd(vx.f, vy.f);
  const __m256d vg = GatherInterior4(g.gas_v, iv, a.v_row, sv0, sv1, sv2, sv3);
  const __m256d gy = GatherInterior4(g.dpdy, iv, a.v_row, sv0, sv1, sv2, sv3);
  // Cells: x nodes of v, y nodes of u (eps_g; the drag scatter).
  const __m256d sc0 = _mm256_mul_pd(vx.g, uy.g), sc1 = _mm256_mul_pd(vx.f, uy.g);
  const __m256d sc2 = _mm256_mul_pd(vx.g, uy.f), sc3 = _mm256_mul_pd(vx.f, uy.f);
  const __m256d eps_raw =
      GatherInterior4(g.eps_g, b.cell_node0 + q, a.cell_row, sc0, sc1, sc2, sc3);
  const int ok_bits = _mm256_movemask_pd(ok);
  for (int l = 0; l < 4; ++l) b.interior[q + l] = (ok_bits >> l) & 1;
  _mm256_store_pd(b.cell_w0 + q, sc0);
  _mm256_store_pd(b.cell_w1 + q, sc1);
  _mm256_store_pd(b.cell_w2 + q, sc2);
  _mm256_store_pd(b.cell_w3 + q, sc3);
  _mm256_store_pd(b.gas_u + q, ug);
  _mm256_store_pd(b.gas_v + q, vg);
  const __m256d inv_rho = _mm256_set1_pd(g.inv_rho_s);
  _mm256_store_pd(b.accel_x + q, _mm256_mul_pd(_mm256_xor_pd(gx, neg), inv_rho));
  _mm256_store_pd(b.accel_y + q, _mm256_sub_pd(_mm256_mul_pd(_mm256_xor_pd(gy, neg), inv_rho),
                                               _mm256_set1_pd(g.gravity_net)));
  // eps_raw < eps_min ? eps_min : (eps_raw > 1 ? 1 : eps_raw); a NaN stays a NaN.
  const __m256d e_min = _mm256_set1_pd(g.eps_g_min);
  const __m256d capped = _mm256_blendv_pd(eps_raw, one, _mm256_cmp_pd(eps_raw, one, _CMP_GT_OQ));
  _mm256_store_pd(b.eps_g + q,
                  _mm256_blendv_pd(capped, e_min, _mm256_cmp_pd(eps_raw, e_min, _CMP_LT_OQ)));
  const __m256d wx = _mm256_sub_pd(ug, _mm256_loadu_pd(s[2]));
  const __m256d wy = _mm256_sub_pd(vg, _mm256_loadu_pd(s[3]));
  _mm256_store_pd(b.slip_sq + q, _mm256_add_pd(_mm256_mul_pd(wx, wx), _mm256_mul_pd(wy, wy)));
}

// The kAvx2 backend: GatherFour over the block. The last pass of a short block reads padded
// copies of x, y, u, v and writes the spare slots of the block, which nothing reads.
void GatherBlockAvx2(const GatherFields& g, const ParcelState& p, std::size_t first, int nb,
                     ParcelBlock& b) {
  const InteriorAxes a = InteriorAxesOf(g);
  for (int q = 0; q < nb; q += 4) {
    const std::size_t k = first + q;
    alignas(32) double pad[4][4];
    const double* s[4] = {p.x + k, p.y + k, p.u + k, p.v + k};
    if (q + 4 > nb) {
      for (int c = 0; c < 4; ++c) {
        for (int l = 0; l < 4; ++l) pad[c][l] = q + l < nb ? s[c][l] : 0.0;
        s[c] = pad[c];
      }
    }
    GatherFour(g, a, s, q, b);
  }
}
#endif

}  // namespace

GatherBackend VectorGatherBackend() {
#if defined(__AVX2__)
  return GatherBackend::kAvx2;
#else
  return GatherBackend::kSimd;
#endif
}

void GatherParcel(const GatherFields& g, double x, double y, double u, double v, int q,
                  ParcelBlock& b) {
  // Eq. (27) stencils: u and dp/dx on the x-faces, v on the y-faces, dp/dy on the y-faces
  // (extrapolated at the walls), eps_g on the cell centres. The lattices share nodes axis by axis
  // (ParcelPush's constructor checks it), so away from the edges one axis evaluation serves
  // several of them.
  AxisWeights xu = WeightsOnAxis(x, g.u_faces.x), xv, xg, xc;
  const bool x_inside = InteriorWeights(NodeUnits(x, g.v_faces.x), g.v_faces.x.n, xv);
  if (x_inside) {
    xg = xv;
    xc = xv;
  } else {
    xv = WeightsOnAxis(x, g.v_faces.x);
    xg = WeightsOnAxis(x, g.dpdy_faces.x);
    xc = WeightsOnAxis(x, g.cells.x);
  }
  const AxisWeights yv = WeightsOnAxis(y, g.v_faces.y);  // dpdy_faces.y is the same axis
  AxisWeights yu, yc;
  if (InteriorWeights(NodeUnits(y, g.u_faces.y), g.u_faces.y.n, yu)) {
    yc = yu;
  } else {
    yu = WeightsOnAxis(y, g.u_faces.y);
    yc = WeightsOnAxis(y, g.cells.y);
  }
  const Stencil su = StencilOf(xu, yu, g.u_faces.stride);
  const Stencil sv = StencilOf(xv, yv, g.v_faces.stride);
  const Stencil sg = x_inside ? sv : StencilOf(xg, yv, g.dpdy_faces.stride);
  b.cell_stencil[q] = StencilOf(xc, yc, g.cells.stride);
  const double ug = Gather(su, g.gas_u);
  const double vg = Gather(sv, g.gas_v);
  const double eps_raw = Gather(b.cell_stencil[q], g.eps_g);
  b.gas_u[q] = ug;
  b.gas_v[q] = vg;
  // Eq. (12) per unit mass: buoyancy -grad p / rho_s and gravity.
  b.accel_x[q] = -Gather(su, g.dpdx) * g.inv_rho_s;
  b.accel_y[q] = -Gather(sg, g.dpdy) * g.inv_rho_s - g.gravity_net;
  b.eps_g[q] = eps_raw < g.eps_g_min ? g.eps_g_min : (eps_raw > 1.0 ? 1.0 : eps_raw);
  const double wx = ug - u, wy = vg - v;
  b.slip_sq[q] = wx * wx + wy * wy;
}

void GatherBlock(GatherBackend backend, const GatherFields& g, const ParcelState& p,
                 std::size_t first, int nb, ParcelBlock& b) {
  switch (backend) {
#if defined(__AVX2__)
    case GatherBackend::kAvx2:
      GatherBlockAvx2(g, p, first, nb, b);
      break;
#else
    case GatherBackend::kAvx2:  // not in this build: the same loop in omp simd
#endif
    case GatherBackend::kSimd:
      GatherBlockSimd(g, p, first, nb, b);
      break;
    case GatherBackend::kPerParcel:
      for (int q = 0; q < nb; ++q) b.interior[q] = 0;
      break;
  }
  for (int q = 0; q < nb; ++q) {
    if (b.interior[q]) continue;
    const std::size_t k = first + q;
    GatherParcel(g, p.x[k], p.y[k], p.u[k], p.v[k], q, b);
  }
}

}  // namespace riser::solver
