// Counting sort into cells and sub-cells (solver/cell_sort.h).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "solver/cell_sort.h"
#include "solver/rng.h"

#ifdef _OPENMP
#include <omp.h>
#endif

namespace riser::solver {
namespace {

Grid TestGrid() {
  Grid g;
  g.nx = 7;
  g.ny = 5;
  g.width_m = 0.07;
  g.height_m = 0.1;
  return g;
}

Parcels RandomParcels(std::size_t n, const Grid& g) {
  Parcels p;
  const CounterRng rng(3, RngPurpose::kInitialState);
  for (std::size_t k = 0; k < n; ++k) {
    double r[4];
    rng.Uniform4(0, k, 0, r);
    p.push_back(r[0] * g.width_m, r[1] * g.height_m, r[2], r[3], 0, 100 + k);
  }
  p.x[0] = g.width_m;  // on the far edge: must land in the last column
  p.y[1] = -1e-12;     // just outside: nearest edge cell
  return p;
}

TEST(Dsmc, CellSortIsAStableCountingSortIntoSubcells) {
  const Grid g = TestGrid();
  const Parcels p = RandomParcels(5000, g);
  CellSort s(g, 3, 2);
  s.Sort(p);
  ASSERT_EQ(s.offsets().size(), g.cells() * 6 + 1);
  EXPECT_EQ(s.offsets().back(), p.size());
  std::vector<int> seen(p.size(), 0);
  for (std::size_t key = 0; key < g.cells() * 6; ++key) {
    for (std::size_t slot = s.offsets()[key]; slot < s.offsets()[key + 1]; ++slot) {
      const std::size_t k = s.order()[slot];
      ++seen[k];
      EXPECT_EQ(s.Key(p.x[k], p.y[k]), key);
      if (slot > s.offsets()[key]) {
        EXPECT_LT(s.order()[slot - 1], k);  // stable
      }
    }
  }
  for (int c : seen) EXPECT_EQ(c, 1);
  // Sub-cell key: cell(i, j) * 6 + local row * 3 + local column.
  const double fx = g.dx() / 3, fy = g.dy() / 2;
  EXPECT_EQ(s.Key(4.5 * fx, 3.5 * fy), g.cell(1, 1) * 6 + 1 * 3 + 1);  // fine (4, 3)
  EXPECT_EQ(s.Key(g.width_m, 0), g.cell(6, 0) * 6 + 2);
  // A cell is the union of its sub-cells.
  EXPECT_EQ(s.cell_begin(3), s.offsets()[18]);
  EXPECT_EQ(s.cell_end(3), s.offsets()[24]);
}

TEST(Dsmc, CellSortSameOrderOnOneAndTwoThreads) {
#ifdef _OPENMP
  const Grid g = TestGrid();
  const Parcels p = RandomParcels(20001, g);
  CellSort a(g, 2, 2), b(g, 2, 2);
  omp_set_num_threads(1);
  a.Sort(p);
  omp_set_num_threads(2);
  b.Sort(p);
  EXPECT_EQ(a.order(), b.order());
  EXPECT_EQ(a.offsets(), b.offsets());
#else
  GTEST_SKIP() << "built without OpenMP";
#endif
}

TEST(Dsmc, PermutingParcelsMatchesTheOrder) {
  const Grid g = TestGrid();
  Parcels p = RandomParcels(3000, g);
  const Parcels orig = p;
  CellSort s(g, 2, 2);
  s.Sort(p);
  const std::vector<std::uint32_t> ord = s.order();
  PermuteBuffers scratch;
  s.ApplyToParcels(p, scratch);
  EXPECT_TRUE(s.order_is_identity());
  for (std::size_t k = 0; k < p.size(); ++k) {
    EXPECT_EQ(p.x[k], orig.x[ord[k]]);
    EXPECT_EQ(p.y[k], orig.y[ord[k]]);
    EXPECT_EQ(p.u[k], orig.u[ord[k]]);
    EXPECT_EQ(p.v[k], orig.v[ord[k]]);
    EXPECT_EQ(p.omega[k], orig.omega[ord[k]]);
    EXPECT_EQ(p.id[k], orig.id[ord[k]]);
  }
}

TEST(Dsmc, ParcelArraysGrowByAQuarterAtATime) {
  // A riser's parcels arrive a few per step: each array, grown by push_back, by the permutation's
  // storage swaps and by the sort, holds at most GrownParcelCapacity(size) = size + max(size / 4,
  // 64), where std::vector's doubling would allow twice the size.
  const Grid g = TestGrid();
  CellSort s(g, 2, 2);
  PermuteBuffers buffers;
  Parcels p;
  const auto check = [&](const auto& a, const char* name) {
    EXPECT_LE(a.capacity(), GrownParcelCapacity(p.size())) << name << " at " << p.size();
  };
  for (std::size_t k = 0; k < 20000; ++k) {
    const double r = static_cast<double>(k % 97) / 97.0;
    p.push_back(r * g.width_m, (1.0 - r) * g.height_m, 0.0, 1.0, 0.0, k);
    if (k % 101 != 0) continue;
    s.Sort(p);
    s.ApplyToParcels(p, buffers);
    check(p.x, "x");
    check(p.y, "y");
    check(p.u, "u");
    check(p.v, "v");
    check(p.omega, "omega");
    check(p.id, "id");
    check(buffers.first, "buffers.first");
    check(buffers.second, "buffers.second");
    check(buffers.ids, "buffers.ids");
    check(s.order(), "order");
  }
}

TEST(Dsmc, CellSortRefusesMoreParcelsThanItsThirtyTwoBitIndices) {
  // order() holds 32-bit parcel indices: 2^32 parcels are refused before anything is read or
  // allocated (hence the null arrays).
  CellSort s(TestGrid(), 1, 1);
  const std::size_t n = std::size_t{1} << 32;
  try {
    s.Sort(nullptr, nullptr, n);
    FAIL() << "no error";
  } catch (const std::length_error& e) {
    EXPECT_NE(std::string(e.what()).find("2^32 - 1 parcels"), std::string::npos) << e.what();
  }
}

TEST(Dsmc, CellSortIsTheStableCountingSortForAnyCountAndForSortedInput) {
  // Whatever the count (none, one, a few, and from kParallelSortMinParcels on, two threads'
  // ranges), the order must be the serial stable counting sort: keys ascending, and within a key
  // the parcels in storage order. Sorted input (the case of every step after the first, where
  // successive parcels mostly share a key) is included.
  const Grid g = TestGrid();
  for (std::size_t n :
       {std::size_t{0}, std::size_t{1}, std::size_t{3}, std::size_t{4}, std::size_t{5},
        std::size_t{7}, std::size_t{9}, std::size_t{1001}, CellSort::kParallelSortMinParcels + 3}) {
    for (int sorted_input = 0; sorted_input < 2; ++sorted_input) {
      Parcels p = RandomParcels(std::max<std::size_t>(n, 2), g);
      while (p.size() > n) p.swap_remove(p.size() - 1);
      CellSort s(g, 2, 3);
      if (sorted_input) {
        PermuteBuffers scratch;
        s.Sort(p);
        s.ApplyToParcels(p, scratch);
      }
      s.Sort(p);
      ASSERT_EQ(s.order().size(), n);
      std::vector<int> seen(n, 0);
      for (std::size_t slot = 0; slot < n; ++slot) {
        const std::size_t k = s.order()[slot];
        ++seen[k];
        if (slot > 0) {
          const std::size_t prev = s.order()[slot - 1];
          const std::uint32_t kp = s.Key(p.x[prev], p.y[prev]), kk = s.Key(p.x[k], p.y[k]);
          ASSERT_TRUE(kp < kk || (kp == kk && prev < k)) << "n " << n << " slot " << slot;
        }
      }
      for (int c : seen) ASSERT_EQ(c, 1) << "n " << n;
      EXPECT_EQ(s.offsets().back(), n);
    }
  }
}

TEST(Dsmc, CellSortPutsNonFinitePositionsInEdgeCells) {
  // A parcel at a non-finite position must still get a key of the grid (the step that made it
  // stops on it afterwards, in Move's divergence test): a NaN goes to the first fine column or
  // row (it fails the clamp's lower test), +inf to the last, -inf to the first. The sort's key
  // loop (vectorised) must give these keys too: each parcel is found in the range of Key's key.
  const Grid g = TestGrid();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  CellSort s(g, 3, 2);
  // Sub-cell key = cell(i, j) * 6 + local row * 3 + local column, on 21 x 10 fine columns/rows.
  const std::uint32_t last_col = g.cell(6, 0) * 6 + 2;     // fine column 20, row 0
  const std::uint32_t top_row = g.cell(0, 4) * 6 + 1 * 3;  // fine column 0, row 9
  EXPECT_EQ(s.Key(nan, nan), 0u);
  EXPECT_EQ(s.Key(inf, 0.0), last_col);
  EXPECT_EQ(s.Key(-inf, 0.0), 0u);
  EXPECT_EQ(s.Key(nan, inf), top_row);
  EXPECT_EQ(s.Key(0.0, -inf), 0u);
  Parcels p = RandomParcels(40, g);  // beyond one vector of the key loop, and a tail
  const double xs[] = {nan, inf, -inf, nan, 0.0, nan, inf};
  const double ys[] = {nan, 0.0, 0.0, inf, -inf, 0.01, nan};
  for (std::size_t k = 0; k < 7; ++k) {
    p.x[5 * k + 1] = xs[k];
    p.y[5 * k + 1] = ys[k];
  }
  s.Sort(p);
  EXPECT_EQ(s.offsets().back(), p.size());
  for (std::size_t key = 0; key < g.cells() * 6; ++key) {
    for (std::size_t slot = s.offsets()[key]; slot < s.offsets()[key + 1]; ++slot) {
      const std::size_t k = s.order()[slot];
      EXPECT_EQ(s.Key(p.x[k], p.y[k]), key) << "parcel " << k;
    }
  }
}

TEST(Dsmc, CellSortRefusesMoreKeysThanItsThirtyTwoBits) {
  // 65536 x 32768 cells: 2^31 keys, one more than the sort's int arithmetic holds. The check
  // comes before the 2^31 offsets (16 GiB) would be allocated.
  Grid g;
  g.nx = 65536;
  g.ny = 32768;
  g.width_m = 1;
  g.height_m = 1;
  try {
    CellSort s(g, 1, 1);
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("2^31 - 1 keys"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace riser::solver
