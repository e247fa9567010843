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
  key_.resize(n);
  order_.resize(n);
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
  std::size_t* const order = order_.data();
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
    for (std::size_t k = b; k < e; ++k) order[h[keys[k]]++] = k;
  }
}

void CellSort::ApplyToParcels(Parcels& p, Parcels& scratch) {
  if (identity_) return;
  // Slot s takes parcel order_[s], into the scratch arrays, which then swap in. Every slot is
  // written once from the old arrays, so the threads (from kParallelSortMinParcels on) change
  // nothing in the result.
  const std::size_t n = p.size();
  scratch.x.resize(n);
  scratch.y.resize(n);
  scratch.u.resize(n);
  scratch.v.resize(n);
  scratch.omega.resize(n);
  scratch.id.resize(n);
  const std::size_t* perm = order_.data();
  const std::ptrdiff_t count = static_cast<std::ptrdiff_t>(n);
#pragma omp parallel for schedule(static) if (n >= kParallelSortMinParcels)
  for (std::ptrdiff_t s = 0; s < count; ++s) {
    const std::size_t k = perm[s];
    scratch.x[s] = p.x[k];
    scratch.y[s] = p.y[k];
    scratch.u[s] = p.u[k];
    scratch.v[s] = p.v[k];
    scratch.omega[s] = p.omega[k];
    scratch.id[s] = p.id[k];
  }
  std::swap(p.x, scratch.x);
  std::swap(p.y, scratch.y);
  std::swap(p.u, scratch.u);
  std::swap(p.v, scratch.v);
  std::swap(p.omega, scratch.omega);
  std::swap(p.id, scratch.id);
  std::iota(order_.begin(), order_.end(), std::size_t{0});
  identity_ = true;
}

}  // namespace riser::solver
