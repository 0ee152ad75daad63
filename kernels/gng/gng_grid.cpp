// Uniform grid for GNG's two nearest neurons; see gng_grid.hpp for the exactness argument.
#include "kernels/gng/gng_grid.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "kernels/gng/gng.hpp"

namespace pcb::gng_detail {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kSqMargin = 1.0 + 1e-5;  // float rounding of sq_dist, see the header

// The squared distances from x to the 8 lanes of block b, as sq_dist computes them (four at a time:
// the same float operations in the same order), into d; bit k of the result: d[k] <= limit.
unsigned block_sq_dists(const CellLists::Block& b, const Vec3f& x, float limit, float* d) {
    static_assert(CellLists::kLanes == 8, "two SSE groups of four per block");
#if defined(__SSE2__)
    const __m128 px = _mm_set1_ps(x.x()), py = _mm_set1_ps(x.y()), pz = _mm_set1_ps(x.z());
    const __m128 lim = _mm_set1_ps(limit);
    unsigned mask = 0;
    for (int g = 0; g < 8; g += 4) {
        const __m128 dx = _mm_sub_ps(px, _mm_load_ps(b.x + g));
        const __m128 dy = _mm_sub_ps(py, _mm_load_ps(b.y + g));
        const __m128 dz = _mm_sub_ps(pz, _mm_load_ps(b.z + g));
        const __m128 d2 = _mm_add_ps(_mm_add_ps(_mm_mul_ps(dx, dx), _mm_mul_ps(dy, dy)),
                                     _mm_mul_ps(dz, dz));  // the order of sq_dist
        _mm_storeu_ps(d + g, d2);
        mask |= static_cast<unsigned>(_mm_movemask_ps(_mm_cmple_ps(d2, lim))) << g;
    }
    return mask;
#else
    unsigned mask = 0;
    for (uint32_t k = 0; k < 8; ++k) {
        d[k] = sq_dist(x, Vec3f(b.x[k], b.y[k], b.z[k]));
        mask |= (d[k] <= limit ? 1u : 0u) << k;
    }
    return mask;
#endif
}

// The lanes (bits) holding the least of d[lane] over the lanes in mask (not 0) of 8: SIMD minimum,
// lanes outside mask reading as +inf.
unsigned least_lanes(const float* d, unsigned mask) {
#if defined(__SSE2__)
    alignas(16) static constexpr uint32_t kNibble[16][4] = {
        {0, 0, 0, 0},     {~0u, 0, 0, 0},     {0, ~0u, 0, 0},     {~0u, ~0u, 0, 0},
        {0, 0, ~0u, 0},   {~0u, 0, ~0u, 0},   {0, ~0u, ~0u, 0},   {~0u, ~0u, ~0u, 0},
        {0, 0, 0, ~0u},   {~0u, 0, 0, ~0u},   {0, ~0u, 0, ~0u},   {~0u, ~0u, 0, ~0u},
        {0, 0, ~0u, ~0u}, {~0u, 0, ~0u, ~0u}, {0, ~0u, ~0u, ~0u}, {~0u, ~0u, ~0u, ~0u}};
    const __m128 inf = _mm_set1_ps(std::numeric_limits<float>::infinity());
    const __m128 mlo = _mm_load_ps(reinterpret_cast<const float*>(kNibble[mask & 15]));
    const __m128 mhi = _mm_load_ps(reinterpret_cast<const float*>(kNibble[mask >> 4]));
    const __m128 a = _mm_or_ps(_mm_and_ps(mlo, _mm_loadu_ps(d)), _mm_andnot_ps(mlo, inf));
    const __m128 c = _mm_or_ps(_mm_and_ps(mhi, _mm_loadu_ps(d + 4)), _mm_andnot_ps(mhi, inf));
    __m128 m = _mm_min_ps(a, c);  // then the minimum of all eight in every lane
    m = _mm_min_ps(m, _mm_shuffle_ps(m, m, _MM_SHUFFLE(1, 0, 3, 2)));
    m = _mm_min_ps(m, _mm_shuffle_ps(m, m, _MM_SHUFFLE(2, 3, 0, 1)));
    return (static_cast<unsigned>(_mm_movemask_ps(_mm_cmpeq_ps(a, m))) |
            static_cast<unsigned>(_mm_movemask_ps(_mm_cmpeq_ps(c, m))) << 4) &
           mask;
#else
    float least = std::numeric_limits<float>::infinity();
    for (unsigned k = 0; k < 8; ++k)
        if (mask >> k & 1u) least = std::min(least, d[k]);
    unsigned out = 0;
    for (unsigned k = 0; k < 8; ++k) out |= (mask >> k & 1u) && d[k] == least ? 1u << k : 0u;
    return out;
#endif
}

struct Best {
    NearestTwo r;
    float d1 = std::numeric_limits<float>::infinity(), d2 = d1;
    // (d, id) enters the two smallest (lexicographically). Selects, not branches: which case
    // applies is data-dependent and mispredicts often. beats1 implies beats2 ((d1, first) <=
    // (d2, second)); neither leaves both as they were. An equal distance (rare: the one branch)
    // compares the ids.
    void offer(float d, uint32_t id) {
        if (d == d1 || d == d2) return offer_tie(d, id);
        const bool beats1 = d < d1, beats2 = d < d2;
        const float new_d2 = beats1 ? d1 : beats2 ? d : d2;
        const uint32_t new_second = beats1 ? r.first : beats2 ? id : r.second;
        d1 = beats1 ? d : d1, r.first = beats1 ? id : r.first;
        d2 = new_d2, r.second = new_second;
    }
    void offer_tie(float d, uint32_t id) {
        if (d < d1 || (d == d1 && id < r.first)) {
            d2 = d1, r.second = r.first;
            d1 = d, r.first = id;
        } else if (d < d2 || (d == d2 && id < r.second)) {
            d2 = d, r.second = id;
        }
    }
    // Could something at squared lower bound lb2 still enter the top two? (Always while fewer
    // than two were seen: d2 is infinite.)
    bool may_enter(double lb2) const { return lb2 <= static_cast<double>(d2) * kSqMargin; }
};

}  // namespace

GngGrid::GngGrid(const Vec3f& lo, const Vec3f& hi) {
    double magnitude = 0.0;
    for (int d = 0; d < 3; ++d) {
        lo_[d] = lo[d];
        extent_[d] = std::max(0.0, static_cast<double>(hi[d]) - lo_[d]);
        magnitude = std::max({magnitude, std::abs(lo_[d]), std::abs(static_cast<double>(hi[d]))});
    }
    slack_ = 1e-12 * (magnitude + *std::max_element(extent_.begin(), extent_.end()));
    set_cell(std::max(1e-30, *std::max_element(extent_.begin(), extent_.end())));
}

void GngGrid::set_cell(double cell_m) {
    cell_m_ = cell_m, inv_cell_ = 1.0 / cell_m;
    for (int d = 0; d < 3; ++d)
        dim_[d] = std::max(1, static_cast<int>(std::ceil(extent_[d] * inv_cell_))),
        last_[d] = dim_[d] - 1;
    lists_.reset(static_cast<size_t>(dim_[0]) * dim_[1] * dim_[2]);
}

// Lower bound on the distance from x to any neuron outside the block of cells within Chebyshev
// distance r of c; infinite when the block covers the grid.
double GngGrid::block_bound(const std::array<int, 3>& c, int r, const double* x) const {
    double bound = kInf;
    for (int d = 0; d < 3; ++d) {
        if (c[d] - r > 0) bound = std::min(bound, x[d] - (lo_[d] + (c[d] - r) * cell_m_));
        if (c[d] + r + 1 < dim_[d])
            bound = std::min(bound, lo_[d] + (c[d] + r + 1) * cell_m_ - x[d]);
    }
    return bound == kInf ? kInf : std::max(0.0, bound - slack_);
}

// The per-query state of the ring search: the signal, its cell, the squared gaps to the slabs
// of the neighbouring cells, the best two so far.
struct GngGrid::Query {
    const GngGrid& grid;
    const Vec3f& x;
    double xd[3];
    std::array<int, 3> c;
    // Per axis, the neighbouring slabs that exist (offset -1 first, then +1): how many, their
    // squared gaps, their index steps from cell c.
    int sides[3];
    double side_gap2[3][2];
    ptrdiff_t side_step[3][2];
    size_t base = 0;  // index of cell c
    Best best;

    Query(const GngGrid& g, const Vec3f& p) : grid(g), x(p), xd{p.x(), p.y(), p.z()} {
        const ptrdiff_t stride[3] = {1, grid.dim_[0],
                                     static_cast<ptrdiff_t>(grid.dim_[0]) * grid.dim_[1]};
        grid.cell_coords(p, c.data());
        for (int d = 0; d < 3; ++d) {
            sides[d] = 0;
            for (int o = -1; o <= 1; o += 2) {
                if (c[d] + o < 0 || c[d] + o >= grid.dim_[d]) continue;
                const double gap = grid.axis_gap(d, c[d] + o, xd[d]);
                side_gap2[d][sides[d]] = gap * gap;
                side_step[d][sides[d]++] = o * stride[d];
            }
        }
        base = (static_cast<size_t>(c[2]) * grid.dim_[1] + c[1]) * grid.dim_[0] + c[0];
    }
    size_t index(int i, int j, int k) const {
        return (static_cast<size_t>(k) * grid.dim_[1] + j) * grid.dim_[0] + i;
    }
    void visit_cell(size_t cell) {  // CellLists::for_each_block, written out to stay inline
        const CellLists& lists = grid.lists_;
        uint32_t left = 0, b = lists.first_block(static_cast<uint32_t>(cell), left);
        for (; left > CellLists::kLanes; left -= CellLists::kLanes, b = lists.next(b))
            visit_block(lists.block(b), CellLists::kLanes);
        if (left > 0) visit_block(lists.block(b), left);
    }
    // The lanes that may enter the best two go through offer; of three or more (the signal's own
    // cell, visited first, offers nearly all its lanes), only the block's two smallest, which is
    // the same: the two smallest of a union are among the two smallest of its parts.
    void visit_block(const CellLists::Block& b, uint32_t lanes) {
        alignas(16) float d[CellLists::kLanes];
        unsigned mask = block_sq_dists(b, x, best.d2, d) & ((1u << lanes) - 1u);
#if defined(__SSE2__)
        const unsigned but_lowest = mask & (mask - 1);
        if ((but_lowest & (but_lowest - 1)) != 0) {  // three or more lanes
            unsigned k[2];
            if (two_smallest(d, mask, k)) {
                best.offer(d[k[0]], b.id[k[0]]);
                best.offer(d[k[1]], b.id[k[1]]);
                return;
            }
        }
#endif
        for (; mask != 0; mask &= mask - 1) {
            const int k = __builtin_ctz(mask);
            best.offer(d[k], b.id[k]);
        }
    }
#if defined(__SSE2__)
    // The lanes k[0], k[1] of the smallest and second smallest of d[lane] over the lanes in mask
    // (>= 2 of 8): false when either value is not unique (a tie, rare), where the caller offers
    // every lane instead (ties go by neuron id).
    static bool two_smallest(const float* d, unsigned mask, unsigned* k) {
        for (int pass = 0; pass < 2; ++pass) {
            const unsigned eq = least_lanes(d, mask);
            if ((eq & (eq - 1)) != 0) return false;  // tie
            k[pass] = static_cast<unsigned>(__builtin_ctz(eq));
            mask &= ~eq;
        }
        return true;
    }
#endif
    void visit_offset(ptrdiff_t step) { visit_cell(static_cast<size_t>(base + step)); }
    // After cell c alone: nothing beyond its faces can enter the best two.
    bool settled0() const {
        double bound2 = kInf;
        for (int d = 0; d < 3; ++d)
            for (int s = 0; s < sides[d]; ++s) bound2 = std::min(bound2, side_gap2[d][s]);
        return !best.may_enter(bound2);
    }
    // Ring 1, where nearly every search ends: per axis the neighbouring slabs that may still hold
    // one of the two nearest, then the cells they span: those sharing a face with cell c first,
    // then an edge, then a corner (each one's gap bounds those after it that it is part of, so
    // the best two tighten early and prune more); each only if it may still hold one.
    void visit_ring1() {
        int n[3];
        double g2[3][2];
        ptrdiff_t st[3][2];
        for (int d = 0; d < 3; ++d) {
            n[d] = 0;
            for (int s = 0; s < sides[d]; ++s)
                if (best.may_enter(side_gap2[d][s]))
                    g2[d][n[d]] = side_gap2[d][s], st[d][n[d]++] = side_step[d][s];
        }
        for (int d = 0; d < 3; ++d)
            for (int a = 0; a < n[d]; ++a)
                if (best.may_enter(g2[d][a])) visit_offset(st[d][a]);
        static constexpr int kPairs[3][2] = {{0, 1}, {0, 2}, {1, 2}};
        for (const auto& pair : kPairs) {
            const int d = pair[0], e = pair[1];
            for (int a = 0; a < n[d]; ++a)
                for (int b = 0; b < n[e]; ++b)
                    if (best.may_enter(g2[e][b] + g2[d][a])) visit_offset(st[d][a] + st[e][b]);
        }
        for (int k = 0; k < n[2]; ++k)
            for (int j = 0; j < n[1]; ++j) {
                const double gyz2 = g2[2][k] + g2[1][j];
                for (int i = 0; i < n[0]; ++i)
                    if (best.may_enter(gyz2 + g2[0][i]))
                        visit_offset(st[2][k] + st[1][j] + st[0][i]);
            }
    }
    double gap2(int d, int cell) const {
        const double gap = grid.axis_gap(d, cell, xd[d]);
        return gap * gap;
    }
    // Cells at Chebyshev distance r >= 2 from c, those that may still hold one of the two nearest.
    void visit_ring(int r) {
        const auto& dim = grid.dim_;
        for (int k = std::max(0, c[2] - r); k <= std::min(dim[2] - 1, c[2] + r); ++k) {
            const double gz2 = gap2(2, k);
            for (int j = std::max(0, c[1] - r); j <= std::min(dim[1] - 1, c[1] + r); ++j) {
                const double gyz2 = gap2(1, j) + gz2;
                if (!best.may_enter(gyz2)) continue;
                const bool shell = std::abs(k - c[2]) == r || std::abs(j - c[1]) == r;
                for (int i = c[0] - r; i <= c[0] + r; i += shell ? 1 : 2 * r)
                    if (i >= 0 && i < dim[0] && best.may_enter(gap2(0, i) + gyz2))
                        visit_cell(index(i, j, k));
            }
        }
    }
    // No neuron outside the block of Chebyshev radius r >= 1 can enter the best two.
    bool settled(int r) const {
        const double bound = grid.block_bound(c, r, xd);
        return bound == kInf || !best.may_enter(bound * bound);
    }
};

void GngGrid::ahead_guess(uint32_t cell, const Vec3f& x, const WinnerPrefetch& hint) const {
    uint32_t count = 0;
    const uint32_t b = cell < lists_.cells() ? lists_.first_block(cell, count) : CellLists::kNil;
    if (b == CellLists::kNil) return;
    const CellLists::Block& block = lists_.block(b);
    float d[CellLists::kLanes];
    block_sq_dists(block, x, 0.f, d);
    const unsigned lanes = (1u << std::min(count, CellLists::kLanes)) - 1u;
    const uint32_t id = block.id[__builtin_ctz(least_lanes(d, lanes))];  // any nearest will do
    lists_.prefetch(id);
    hint(id);
}

NearestTwo GngGrid::nearest_two(const Vec3f& x, const WinnerPrefetch& hint) const {
    Query q(*this, x);
    q.visit_cell(q.base);
    if (q.best.r.first != UINT32_MAX) {  // the first guess: see WinnerPrefetch
        lists_.prefetch(q.best.r.first);
        hint(q.best.r.first);
    }
    if (!q.settled0()) {
        q.visit_ring1();
        for (int r = 2; !q.settled(r - 1); ++r) q.visit_ring(r);
    }
    NearestTwo out = q.best.r;
    out.d2_first = q.best.d1, out.d2_second = q.best.d2;
    return out;
}

void GngGrid::insert(uint32_t id, const Vec3f& p) { lists_.add(id, cell_of(p), p); }

void GngGrid::relocate(uint32_t id, uint32_t cell, const Vec3f& p) {
    lists_.remove(id);
    lists_.add(id, cell, p);
}

void GngGrid::remove(uint32_t id) { lists_.remove(id); }

void GngGrid::rename(uint32_t from, uint32_t to) { lists_.rename(from, to); }

size_t GngGrid::occupied(const std::vector<Vec3f>& pos, double cell_m) const {
    std::vector<uint64_t> keys;
    keys.reserve(pos.size());
    const double inv = 1.0 / cell_m;
    for (const auto& p : pos) {
        uint64_t key = 0;
        for (int d = 0; d < 3; ++d)
            key = key * 2097152 + static_cast<uint64_t>(std::clamp(
                                      std::floor((p[d] - lo_[d]) * inv), 0.0, 2097151.0));
        keys.push_back(key);
    }
    std::sort(keys.begin(), keys.end());
    return static_cast<size_t>(std::unique(keys.begin(), keys.end()) - keys.begin());
}

std::vector<Vec3f> GngGrid::positions(size_t n) const {
    std::vector<Vec3f> out(n);
    for (uint32_t id = 0; id < n; ++id) out[id] = position(id);
    return out;
}

void GngGrid::rebuild(size_t neurons) {
    const std::vector<Vec3f> pos = positions(neurons);
    const double n = static_cast<double>(pos.size());
    const double longest = *std::max_element(extent_.begin(), extent_.end());
    double volume = 1.0;
    for (double e : extent_) volume *= std::max(e, 1e-3 * longest);
    double cell_m = std::cbrt(volume * kPerCell / n);
    for (int it = 0; it < 4 && longest > 0.0; ++it) {  // surfaces: occupancy grows ~ cell_m^2
        const double per_cell = n / static_cast<double>(occupied(pos, cell_m));
        if (std::abs(std::log(per_cell / kPerCell)) < 0.2) break;
        cell_m *= std::clamp(std::sqrt(kPerCell / per_cell), 0.25, 4.0);
    }
    cell_m = std::max(cell_m, std::cbrt(volume / kMaxCells));
    set_cell(std::max(cell_m, 1e-30));
    for (uint32_t id = 0; id < pos.size(); ++id) insert(id, pos[id]);
    rebuild_at_ = std::max(pos.size() + 1, static_cast<size_t>(std::ceil(kGrowth * n)));
}

}  // namespace pcb::gng_detail
