// Uniform grid over the signals' bounding box for GNG's two-nearest-neuron search (Fišer, Faigl
// & Kulich 2013). Each cell holds its neurons' ids and positions (gng_cells.hpp), so a move
// across a cell border, an insertion and a removal are O(1).
//
// Exact search: the signal's cell, then the cells at Chebyshev distance r = 1, 2, ... around it.
// A neuron is stored in the cell its position falls in, clamped to the grid (a neuron can round
// an ulp out of the box; clamped, it only lies farther from the cells beyond). A cell is skipped,
// and the search stops after ring r, only when a certified lower bound b on the distance from the
// signal to anything in the cell (outside the visited block) satisfies b^2 > d2_second (1 + 1e-5):
// the margin covers the float rounding of sq_dist (relative error < 4e-7), and b is shrunk by
// 1e-12 of the grid's coordinate magnitude for the double rounding of cell assignment. Whatever
// is skipped could neither beat nor tie the current second, so the result is the lexicographic
// (sq_dist, index) minimum a linear scan finds. Nearly every search ends after ring 1, whose
// cells are enumerated as a product of the per-axis offsets that can still matter.
//
// Adaptation: the grid is rebuilt each time the network has grown by kGrowth = 1.5 since the last
// build (Fišer et al. enlarge theirs by a factor when the neuron density passes a threshold). The
// cell edge is chosen so that occupied cells hold ~kPerCell neurons on average, counted on the
// current neurons (a scan's neurons lie on surfaces, so a volume density would leave most cells
// empty); kPerCell = 6 was the fastest of 2..12 on a room_scan view. Cells are capped at
// kMaxCells.
#pragma once

#include <array>
#include <cstdint>
#include <vector>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "core/types.hpp"
#include "kernels/gng/gng.hpp"
#include "kernels/gng/gng_cells.hpp"

namespace pcb::gng_detail {

struct NearestTwo {
    uint32_t first = UINT32_MAX, second = UINT32_MAX;
    float d2_first = 0.f, d2_second = 0.f;
};

/// Per-neuron arrays the caller reads for the winner right after a search (its links, its heap
/// slot): the search prefetches their entries for its first guess (the nearest neuron of the
/// signal's own cell, nearly always the winner) while it scans the neighbouring cells, which
/// hides those cache misses behind the scan. A hint only; the result does not depend on it.
struct WinnerPrefetch {
    const char* lines2 = nullptr;  // neuron i's two cache lines at lines2 + i * stride
    size_t stride = 0;
    const uint32_t* word = nullptr;  // neuron i's word at word + i
    void operator()(uint32_t i) const {
        if (lines2 == nullptr) return;
        __builtin_prefetch(lines2 + i * stride);
        __builtin_prefetch(lines2 + i * stride + 64);
        __builtin_prefetch(word + i);
    }
};

class GngGrid {
public:
    static constexpr double kGrowth = 1.5;
    static constexpr double kPerCell = 6.0;
    static constexpr double kMaxCells = 1 << 22;

    /// A grid over the box [lo, hi], one cell until the first rebuild.
    GngGrid(const Vec3f& lo, const Vec3f& hi);
    /// Chooses the cell edge for neurons 0..n-1 (all there are) and reinserts them.
    void rebuild(size_t n);
    /// True when pos.size() calls for a rebuild.
    bool wants_rebuild(size_t neurons) const { return neurons >= rebuild_at_; }

    void insert(uint32_t id, const Vec3f& p);
    /// Neuron id moves to move_toward(position, x, eps). (Inline: nearly every move stays in its
    /// cell; the move to another cell is out of line.)
    void move_toward(uint32_t id, const Vec3f& x, float eps) {
        const CellLists::Where w = lists_.where(id);
        const Vec3f p = gng_detail::move_toward(lists_.position(w), x, eps);
        const uint32_t cell = cell_of(p);
        if (cell == w.cell) return lists_.set_position(w, p);
        relocate(id, cell, p);
    }
    Vec3f position(uint32_t id) const { return lists_.position(id); }
    void prefetch(uint32_t id) const { lists_.prefetch(id); }
    std::vector<Vec3f> positions(size_t n) const;  // of neurons 0..n-1
    void remove(uint32_t id);
    void rename(uint32_t from, uint32_t to);  // neuron `from` takes the free id `to`

    // A look-ahead for a later signal x, in three calls one signal apart (see GngTrainer::step):
    // ahead_cell(x) (its cell, whose directory entry is prefetched), ahead_block(cell) (the cell's
    // first block is prefetched), ahead_guess(cell, x, hint) (the nearest neuron of that block,
    // whose hint entries are prefetched). Prefetches only: reading stale state is harmless, and a
    // cell index from before a rebuild is bounds-checked.
    uint32_t ahead_cell(const Vec3f& x) const {
        const uint32_t cell = cell_of(x);
        lists_.prefetch_cell(cell);
        return cell;
    }
    void ahead_block(uint32_t cell) const {
        uint32_t count = 0;
        const uint32_t b =
            cell < lists_.cells() ? lists_.first_block(cell, count) : CellLists::kNil;
        if (b != CellLists::kNil) {
            __builtin_prefetch(&lists_.block(b));
            __builtin_prefetch(reinterpret_cast<const char*>(&lists_.block(b)) + 64);
        }
    }
    void ahead_guess(uint32_t cell, const Vec3f& x, const WinnerPrefetch& hint) const;
    /// The two nearest of the >= 2 neurons stored.
    NearestTwo nearest_two(const Vec3f& x, const WinnerPrefetch& hint = {}) const;
    size_t cells() const { return lists_.cells(); }
    double cell_m() const { return cell_m_; }

private:
    void set_cell(double cell_m);
    void relocate(uint32_t id, uint32_t cell, const Vec3f& p);  // to another cell
    uint32_t cell_of(const Vec3f& p) const {
        int c[3];
        cell_coords(p, c);
        return static_cast<uint32_t>((static_cast<size_t>(c[2]) * dim_[1] + c[1]) * dim_[0] + c[0]);
    }
    // Per axis t = (v - lo) / cell (as (v - lo) * inv_cell_, in double), clamped to [0, dim - 1]
    // (neurons may round out of the box), truncated: the cell coordinates of p. The SSE2 path
    // does the same double operations on x and y at once (min/max: the same cell for every
    // finite coordinate, truncation of t in [0, dim - 1] being its floor).
    void cell_coords(const Vec3f& p, int* c) const {
#if defined(__SSE2__)
        const __m128d xy = _mm_cvtps_pd(
            _mm_castsi128_ps(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(p.data()))));
        const __m128d inv = _mm_set1_pd(inv_cell_), zero = _mm_setzero_pd();
        __m128d txy = _mm_mul_pd(_mm_sub_pd(xy, _mm_loadu_pd(lo_.data())), inv);
        txy = _mm_min_pd(_mm_max_pd(txy, zero), _mm_loadu_pd(last_.data()));
        __m128d tz = _mm_mul_sd(_mm_sub_sd(_mm_set_sd(p.z()), _mm_set_sd(lo_[2])), inv);
        tz = _mm_min_sd(_mm_max_sd(tz, zero), _mm_set_sd(last_[2]));
        const __m128i ixy = _mm_cvttpd_epi32(txy);
        c[0] = _mm_cvtsi128_si32(ixy);
        c[1] = _mm_cvtsi128_si32(_mm_shuffle_epi32(ixy, 1));
        c[2] = _mm_cvttsd_si32(tz);
#else
        for (int d = 0; d < 3; ++d) {
            const double t = (p[d] - lo_[d]) * inv_cell_;
            c[d] = static_cast<int>(t < 0.0 ? 0.0 : t > last_[d] ? last_[d] : t);
        }
#endif
    }
    struct Query;
    // Lower bound on |v - u| over u in the slab of `cell` along `axis`: the distance to the slab,
    // less slack_, at least 0. (max(a - v, v - b) is that distance when v lies outside [a, b],
    // negative inside; written with selects, which compile to maxsd.)
    double axis_gap(int axis, int cell, double v) const {
        const double a = lo_[axis] + cell * cell_m_, b = a + cell_m_;
        const double below = a - v, above = v - b;
        const double gap = (below > above ? below : above) - slack_;
        return gap > 0.0 ? gap : 0.0;
    }
    double block_bound(const std::array<int, 3>& c, int r, const double* x) const;
    size_t occupied(const std::vector<Vec3f>& pos, double cell_m) const;

    std::array<double, 3> lo_{}, extent_{};
    std::array<int, 3> dim_{1, 1, 1};
    std::array<double, 3> last_{0.0, 0.0, 0.0};  // dim_ - 1
    double cell_m_ = 1.0, inv_cell_ = 1.0, slack_ = 0.0;
    size_t rebuild_at_ = 3;
    CellLists lists_;
};

}  // namespace pcb::gng_detail
