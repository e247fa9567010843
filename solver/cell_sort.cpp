#include "solver/cell_sort.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <string>
#include <utility>

#ifdef _OPENMP
#include <omp.h>
#endif

namespace riser::solver {

namespace {

// cells x sub-cells, which must fit KeyMap's arithmetic: the keys are 32-bit and the cell is
// computed in int. Checked before anything is allocated for them.
std::size_t CheckedKeyCount(const Grid& grid, int sx, int sy) {
  const std::size_t keys =
      grid.cells() * static_cast<std::size_t>(sx) * static_cast<std::size_t>(sy);
  if (keys > static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max())) {
    throw std::invalid_argument("CellSort: " + std::to_string(grid.cells()) + " cells x " +
                                std::to_string(sx) + " x " + std::to_string(sy) +
                                " sub-cells is more than the sort's 2^31 - 1 keys");
  }
  return keys;
}

}  // namespace

CellSort::CellSort(const Grid& grid, int subcells_x, int subcells_y)
    : grid_(grid),
      sx_(std::max(1, subcells_x)),
      sy_(std::max(1, subcells_y)),
      subcells_per_cell_(sx_ * sy_),
      cells_(grid.cells()),
      keys_(CheckedKeyCount(grid, sx_, sy_)),
      offsets_(keys_ + 1, 0) {}

namespace {

// The constants of CellSort::Key in locals, so that the sort's loop holds them in registers:
// stores to the uint32 key array may alias the grid's int members (signed and unsigned variants of
// a type may alias), so the compiler would otherwise reload and recompute them for every parcel.
struct KeyMap {
  double inv_fine_dx, inv_fine_dy, fx_max, fy_max, inv_sx, inv_sy;
  int nx, sx, sy, s_per_cell;

  // Fine (sub-cell) column and row, clamped in floating point first (this also catches x ==
  // width after a periodic wrap, and non-finite positions land in a valid cell: a NaN fails the
  // first comparison and goes to 0, an infinity to an edge); the cell is the fine index times
  // 1/S, computed without integer division. Selects and 32-bit integer arithmetic only (the key
  // is below 2^32: Sort's keys are 32-bit), so that Sort's key loop vectorises.
  std::uint32_t operator()(double x, double y) const {
    const double tx = x * inv_fine_dx, ty = y * inv_fine_dy;
    const double cx = tx > 0.0 ? tx : 0.0, cy = ty > 0.0 ? ty : 0.0;
    const int fx = static_cast<int>(cx < fx_max ? cx : fx_max);
    const int fy = static_cast<int>(cy < fy_max ? cy : fy_max);
    const int ci = static_cast<int>((fx + 0.5) * inv_sx);
    const int cj = static_cast<int>((fy + 0.5) * inv_sy);
    const int li = fx - ci * sx;
    const int lj = fy - cj * sy;
    const auto cell = static_cast<std::uint32_t>(cj * nx + ci);  // Grid::cell
    return cell * static_cast<std::uint32_t>(s_per_cell) + static_cast<std::uint32_t>(lj * sx + li);
  }
};

// The key's constants for a grid of sx x sy sub-cells per cell.
KeyMap MakeKeyMap(const Grid& g, int sx, int sy) {
  return {sx / g.dx(),
          sy / g.dy(),
          static_cast<double>(g.nx * sx) - 0.5,
          static_cast<double>(g.ny * sy) - 0.5,
          1.0 / sx,
          1.0 / sy,
          g.nx,
          sx,
          sy,
          sx * sy};
}

}  // namespace

std::uint32_t CellSort::Key(double x, double y) const { return MakeKeyMap(grid_, sx_, sy_)(x, y); }

void CellSort::Sort(const double* x, const double* y, std::size_t n) {
  if (n > std::numeric_limits<std::uint32_t>::max()) {
    throw std::length_error("CellSort: " + std::to_string(n) +
                            " parcels is more than the sort's 32-bit parcel indices hold "
                            "(at most 2^32 - 1 parcels)");
  }
  ResizeParcelArray(key_, n);
  ResizeParcelArray(order_, n);
  identity_ = false;
  // Below kParallelSortMinParcels a parallel region costs more than the sort it shares out (and
  // far more on oversubscribed cores, where OpenMP's barriers spin; docs/performance.md): one
  // thread. The permutation is the same for any thread count, so this changes no result.
#ifdef _OPENMP
  const int threads = n < kParallelSortMinParcels ? 1 : omp_get_max_threads();
#else
  const int threads = 1;
#endif
  hist_.assign(static_cast<std::size_t>(threads) * keys_, 0);
  const KeyMap key_map = MakeKeyMap(grid_, sx_, sy_);
  std::uint32_t* const keys = key_.data();
  std::uint32_t* const order = order_.data();
  // Thread t owns parcels [t n / T, (t + 1) n / T); counting per chunk and scattering chunk by
  // chunk in thread order reproduces the serial stable counting sort exactly.
#pragma omp parallel num_threads(threads)
  {
#ifdef _OPENMP
    const int t = omp_get_thread_num();
#else
    const int t = 0;
#endif
    const std::size_t b = n * t / threads;
    const std::size_t e = n * (t + 1) / threads;
    std::size_t* h = hist_.data() + static_cast<std::size_t>(t) * keys_;
    // The keys first, in a loop of its own, which vectorises (the histogram's increments, which
    // do not, would keep it scalar); then the histogram.
#pragma omp simd
    for (std::size_t k = b; k < e; ++k) keys[k] = key_map(x[k], y[k]);
    for (std::size_t k = b; k < e; ++k) ++h[keys[k]];
#pragma omp barrier
#pragma omp single
    {
      std::size_t running = 0;
      for (std::size_t key = 0; key < keys_; ++key) {
        offsets_[key] = running;
        for (int tt = 0; tt < threads; ++tt) {
          std::size_t& c = hist_[static_cast<std::size_t>(tt) * keys_ + key];
          const std::size_t count = c;
          c = running;  // becomes the write position of thread tt for this key
          running += count;
        }
      }
      offsets_[keys_] = running;
    }
    for (std::size_t k = b; k < e; ++k) order[h[keys[k]]++] = static_cast<std::uint32_t>(k);
  }
}

namespace {

// Two arrays of ApplyToParcels, inside its parallel region: buffer slot s takes the array's
// parcel perm[s] (the threads share the slots out), then each buffer and its array swap storage.
// Every slot is written once from the old arrays, so the thread count changes nothing in the
// result. The loop's barrier and the single's keep the next pair's loop from writing a buffer
// (now an old array's storage) before every thread has read the old arrays and the swaps are done.
// Two arrays a pass rather than one: a pass reads perm once, and two streams of gathers keep the
// memory busier than one (the pass of all six would need a buffer for each).
template <class A, class B>
void PermutePair(const std::uint32_t* perm, std::ptrdiff_t count, std::vector<A>& a,
                 std::vector<A>& buffer_a, std::vector<B>& b, std::vector<B>& buffer_b) {
  const A* const from_a = a.data();
  const B* const from_b = b.data();
  A* const to_a = buffer_a.data();
  B* const to_b = buffer_b.data();
#pragma omp for schedule(static)
  for (std::ptrdiff_t s = 0; s < count; ++s) {
    const std::uint32_t k = perm[s];
    to_a[s] = from_a[k];
    to_b[s] = from_b[k];
  }
#pragma omp single
  {
    std::swap(a, buffer_a);
    std::swap(b, buffer_b);
  }
}

}  // namespace

void CellSort::ApplyToParcels(Parcels& p, PermuteBuffers& buffers) {
  if (identity_) return;
  // A buffer that has swapped with an array holds that array's old storage, of n elements, so
  // only the sizing here can allocate, not the passes.
  const std::size_t n = p.size();
  ResizeParcelArray(buffers.first, n);
  ResizeParcelArray(buffers.second, n);
  ResizeParcelArray(buffers.ids, n);
  const std::uint32_t* const perm = order_.data();
  const std::ptrdiff_t count = static_cast<std::ptrdiff_t>(n);
#pragma omp parallel if (n >= kParallelSortMinParcels)
  {
    PermutePair(perm, count, p.x, buffers.first, p.y, buffers.second);
    PermutePair(perm, count, p.u, buffers.first, p.v, buffers.second);
    PermutePair(perm, count, p.omega, buffers.first, p.id, buffers.ids);
  }
  std::iota(order_.begin(), order_.end(), std::uint32_t{0});
  identity_ = true;
}

}  // namespace riser::solver
