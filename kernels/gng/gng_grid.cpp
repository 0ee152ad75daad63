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

struct Best {
    NearestTwo r;
    float d1 = std::numeric_limits<float>::infinity(), d2 = d1;
    void offer(float d, uint32_t id) {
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
        dim_[d] = std::max(1, static_cast<int>(std::ceil(extent_[d] * inv_cell_)));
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
    double side_gap2[3][3];  // [axis][offset + 1]: squared gap to cell c + offset's slab, 0 at 0
    bool side_inside[3][3];  // that cell exists
    size_t base = 0;         // index of cell c
    Best best;

    Query(const GngGrid& g, const Vec3f& p) : grid(g), x(p), xd{p.x(), p.y(), p.z()} {
        for (int d = 0; d < 3; ++d) {
            c[d] = grid.axis_cell(d, xd[d]);
            for (int o = -1; o <= 1; o += 2) {
                const double gap = grid.axis_gap(d, c[d] + o, xd[d]);
                side_gap2[d][o + 1] = gap * gap;
                side_inside[d][o + 1] = c[d] + o >= 0 && c[d] + o < grid.dim_[d];
            }
            side_gap2[d][1] = 0.0, side_inside[d][1] = true;
        }
        base = index(c[0], c[1], c[2]);
    }
    size_t index(int i, int j, int k) const {
        return (static_cast<size_t>(k) * grid.dim_[1] + j) * grid.dim_[0] + i;
    }
    void visit_cell(size_t cell) {
        grid.lists_.for_each_block(static_cast<uint32_t>(cell),
                                   [&](const CellLists::Block& b, uint32_t lanes) {
                                       for (uint32_t g = 0; g < lanes; g += 4) scan4(b, g, lanes);
                                   });
    }
    // Lanes g..g+3 of block b (those below `lanes`): the distances as sq_dist computes them,
    // four at a time; only those that may enter the best two go through offer.
    void scan4(const CellLists::Block& b, uint32_t g, uint32_t lanes) {
        float d[4];
#if defined(__SSE2__)
        const __m128 dx = _mm_sub_ps(_mm_set1_ps(x.x()), _mm_load_ps(b.x + g));
        const __m128 dy = _mm_sub_ps(_mm_set1_ps(x.y()), _mm_load_ps(b.y + g));
        const __m128 dz = _mm_sub_ps(_mm_set1_ps(x.z()), _mm_load_ps(b.z + g));
        const __m128 d2 = _mm_add_ps(_mm_add_ps(_mm_mul_ps(dx, dx), _mm_mul_ps(dy, dy)),
                                     _mm_mul_ps(dz, dz));  // the order of sq_dist
        _mm_storeu_ps(d, d2);
        unsigned mask =
            static_cast<unsigned>(_mm_movemask_ps(_mm_cmple_ps(d2, _mm_set1_ps(best.d2))));
#else
        unsigned mask = 0;
        for (uint32_t k = 0; k < 4; ++k) {
            d[k] = sq_dist(x, Vec3f(b.x[g + k], b.y[g + k], b.z[g + k]));
            mask |= (d[k] <= best.d2 ? 1u : 0u) << k;
        }
#endif
        if (lanes - g < 4) mask &= (1u << (lanes - g)) - 1u;
        for (; mask != 0; mask &= mask - 1) {
            const int k = __builtin_ctz(mask);
            best.offer(d[k], b.id[g + k]);
        }
    }
    // After cell c alone: nothing beyond its faces can enter the best two.
    bool settled0() const {
        double bound2 = kInf;
        for (int d = 0; d < 3; ++d)
            for (int o = 0; o <= 2; o += 2)
                if (side_inside[d][o]) bound2 = std::min(bound2, side_gap2[d][o]);
        return !best.may_enter(bound2);
    }
    // Ring 1, where nearly every search ends: per axis the offsets whose slab may still hold one
    // of the two nearest, then the cells of their product that may.
    void visit_ring1() {
        int offsets[3][3], count[3] = {0, 0, 0};
        for (int d = 0; d < 3; ++d)
            for (int o = -1; o <= 1; ++o)
                if (side_inside[d][o + 1] && best.may_enter(side_gap2[d][o + 1]))
                    offsets[d][count[d]++] = o;
        const auto sy = static_cast<ptrdiff_t>(grid.dim_[0]);
        const ptrdiff_t sz = sy * grid.dim_[1];
        for (int a = 0; a < count[2]; ++a)
            for (int b = 0; b < count[1]; ++b) {
                const int dz = offsets[2][a], dy = offsets[1][b];
                const double gyz2 = side_gap2[2][dz + 1] + side_gap2[1][dy + 1];
                for (int e = 0; e < count[0]; ++e) {
                    const int dx = offsets[0][e];
                    if ((dx | dy | dz) != 0 && best.may_enter(gyz2 + side_gap2[0][dx + 1]))
                        visit_cell(static_cast<size_t>(static_cast<ptrdiff_t>(base) + dz * sz +
                                                       dy * sy + dx));
                }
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

NearestTwo GngGrid::nearest_two(const Vec3f& x) const {
    Query q(*this, x);
    q.visit_cell(q.base);
    if (!q.settled0()) {
        q.visit_ring1();
        for (int r = 2; !q.settled(r - 1); ++r) q.visit_ring(r);
    }
    NearestTwo out = q.best.r;
    out.d2_first = q.best.d1, out.d2_second = q.best.d2;
    return out;
}

void GngGrid::insert(uint32_t id, const Vec3f& p) { lists_.add(id, cell_of(p), p); }

void GngGrid::update(uint32_t id, const Vec3f& p) {
    const uint32_t cell = cell_of(p);
    if (cell == lists_.cell(id)) return lists_.set_position(id, p);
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
