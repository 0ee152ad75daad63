// The nearest-neighbour grid (see nn_grid.hpp).
#include "kernels/common/nn_grid.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "core/error.hpp"
#include "core/knn.hpp"
#include "core/parallel.hpp"

#if defined(__SSE2__)
#include <xmmintrin.h>
#endif

namespace pcb {
namespace {

constexpr double kPerCell = 10.0;  // target points per occupied cell (8-12 were fastest)
constexpr size_t kPad = 8;         // +inf points after the sorted ones
constexpr int64_t kRings = 4;      // rings searched before a far query goes to the k-d tree

}  // namespace

NnGrid::NnGrid(const std::vector<Vec3f>& target) {
    if (target.size() >= std::numeric_limits<uint32_t>::max())
        throw Error("nearest-neighbour grid: more than 4e9 points");
    std::vector<uint32_t> finite;
    finite.reserve(target.size());
    for (size_t i = 0; i < target.size(); ++i)
        if (target[i].allFinite()) finite.push_back(static_cast<uint32_t>(i));
    const size_t n = finite.size();
    if (n == 0) throw Error("nearest-neighbour grid: no finite target point");
    double hi[3];
    for (int a = 0; a < 3; ++a) lo_[a] = hi[a] = target[finite[0]][a];
    for (const uint32_t i : finite)
        for (int a = 0; a < 3; ++a)
            lo_[a] = std::min(lo_[a], double(target[i][a])),
            hi[a] = std::max(hi[a], double(target[i][a]));
    double extent = 0, magnitude = 0;
    for (int a = 0; a < 3; ++a)
        extent = std::max(extent, hi[a] - lo_[a]),
        magnitude = std::max({magnitude, std::fabs(lo_[a]), std::fabs(hi[a])});
    if (!(extent > 0)) extent = 1.0;  // all points coincide: one cell
    auto set_cell = [&](double h) {
        h_ = h, inv_h_ = 1.0 / h;
        for (int a = 0; a < 3; ++a)
            dims_[a] = static_cast<int64_t>(std::floor((hi[a] - lo_[a]) / h)) + 1,
            last_[a] = double(dims_[a] - 1);
    };
    auto count_of = [&](double h, int axes) {  // cells (axes 3) or (y, z) rows (axes 2)
        double c = 1;
        for (int a = 3 - axes; a < 3; ++a) c *= std::floor((hi[a] - lo_[a]) / h) + 1;
        return c;
    };
    // The cell edge: measure the occupied cells' mean count on a coarse dense grid (at most
    // max(2^20, n) cells), then scale for points on surfaces, which fill cells as h^2:
    // h *= sqrt(kPerCell / mean). Rows (y, z) are kept dense, at most max(2^20, 4n) of them.
    const double dense = std::max(double(1 << 20), double(n));
    double h = extent / std::cbrt(double(n) / kPerCell);
    while (count_of(h, 3) > dense) h *= 1.25;
    {
        set_cell(h);
        std::vector<uint8_t> seen(size_t(dims_[0] * dims_[1] * dims_[2]), 0);
        size_t occupied = 0;
        for (const uint32_t i : finite) {
            int64_t c[3];
            cell_of(target[i], c);
            uint8_t& s = seen[size_t((c[2] * dims_[1] + c[1]) * dims_[0] + c[0])];
            occupied += s == 0;
            s = 1;
        }
        double mean = double(n) / double(occupied);
        if (mean > kPerCell) h *= std::sqrt(kPerCell / mean);
        // A clustered target (a dense blob and a far outlier: the box is mostly empty) still
        // packs the blob into a few cells after one step: measure again at the new edge (the
        // occupied cells counted by sorting, the grid being too large to hold densely) until
        // the mean is near kPerCell. Without it, one outlier made queries O(n) each.
        const bool clustered = mean > 100 * kPerCell;
        for (int it = 0; clustered && it < 8; ++it) {
            std::vector<std::array<int64_t, 3>> cells(n);
            for (size_t k = 0; k < n; ++k)
                for (int a = 0; a < 3; ++a)
                    cells[k][size_t(a)] =
                        static_cast<int64_t>(std::floor((target[finite[k]][a] - lo_[a]) / h));
            std::sort(cells.begin(), cells.end());
            const size_t distinct = size_t(std::unique(cells.begin(), cells.end()) - cells.begin());
            mean = double(n) / double(distinct);
            if (mean <= 2 * kPerCell) break;
            h *= std::max(0.05, std::sqrt(kPerCell / mean));
        }
    }
    // (Rows are indexed by 32 bits: at most 4e9 of them.)
    const double rows_limit = std::min(std::max(double(1 << 20), 4.0 * double(n)), 4e9);
    while (count_of(h, 2) > rows_limit) h *= 1.25;
    set_cell(h);
    // Rounding of (p - lo) / h and of the bounds: generous against double's 1e-16.
    slack_ = 1e-9 * std::max(magnitude, h);
    // Points sorted by (z, y, x) cell: a counting sort by row, then by x within each row (stable).
    const size_t nrow = size_t(dims_[1] * dims_[2]);
    std::vector<uint32_t> row(n), ix(n);
    std::vector<uint32_t> row_first(nrow + 1, 0);
    for (size_t k = 0; k < n; ++k) {
        int64_t c[3];
        cell_of(target[finite[k]], c);
        row[k] = static_cast<uint32_t>(c[2] * dims_[1] + c[1]);
        ix[k] = static_cast<uint32_t>(c[0]);
        ++row_first[row[k] + 1];
    }
    for (size_t r = 1; r <= nrow; ++r) row_first[r] += row_first[r - 1];
    std::vector<uint32_t> by_row(n);
    {
        std::vector<uint32_t> next(row_first.begin(), row_first.end() - 1);
        for (size_t k = 0; k < n; ++k) by_row[next[row[k]]++] = static_cast<uint32_t>(k);
    }
    // Padding read by the 4-lane loops past a row's end: +inf, never nearer than a real point
    // (its float and double squared distances are +inf for every finite query).
    constexpr float kInf = std::numeric_limits<float>::infinity();
    x_.assign(n + kPad, kInf), y_.assign(n + kPad, kInf), z_.assign(n + kPad, kInf);
    row_cells_.assign(nrow + 1, 0);
    cell_x_.clear(), cell_start_.clear();
    for (size_t r = 0; r < nrow; ++r) {
        const uint32_t b = row_first[r], e = row_first[r + 1];
        std::sort(by_row.begin() + b, by_row.begin() + e, [&](uint32_t u, uint32_t v) {
            return ix[u] < ix[v] || (ix[u] == ix[v] && u < v);  // distinct keys: one order
        });
        for (uint32_t s = b; s < e; ++s) {
            const uint32_t k = by_row[s];
            if (s == b || ix[k] != ix[by_row[s - 1]])
                cell_x_.push_back(ix[k]), cell_start_.push_back(s);
            const Vec3f& p = target[finite[k]];
            x_[s] = p.x(), y_[s] = p.y(), z_[s] = p.z();
        }
        row_cells_[r + 1] = static_cast<uint32_t>(cell_x_.size());
    }
    cell_start_.push_back(static_cast<uint32_t>(n));
}

// The sorted points of the occupied cells x0..x1 of row (iy, iz): one contiguous range.
std::pair<uint32_t, uint32_t> NnGrid::row_range(int64_t x0, int64_t x1, int64_t iy,
                                                int64_t iz) const {
    const size_t r = size_t(iz * dims_[1] + iy);
    const uint32_t* cb = cell_x_.data() + row_cells_[r];
    const uint32_t* ce = cell_x_.data() + row_cells_[r + 1];
    const uint32_t* f = std::lower_bound(cb, ce, uint32_t(x0));
    const uint32_t* l = std::upper_bound(f, ce, uint32_t(x1));
    if (f == l) return {0, 0};
    const size_t fi = size_t(f - cell_x_.data()), li = size_t(l - cell_x_.data());
    return {cell_start_[fi], cell_start_[li]};
}

NnGrid::~NnGrid() = default;

// Far from every point seen so far (an outlier query, or an outlier-padded target): the k-d tree
// over the target's points (built on the first such query) gives a near point by float distance;
// every point within that distance (widened by float rounding) is then checked in double.
double NnGrid::far(const Vec3f& p, double best) const {
    std::call_once(tree_once_, [&] {
        const size_t n = cell_start_.back();
        points_.resize(n);
        for (size_t k = 0; k < n; ++k) points_[k] = Vec3f(x_[k], y_[k], z_[k]);
        tree_ = std::make_unique<KdTree>(points_);
    });
    const size_t j = tree_->nearest(p);
    const double q[3] = {p.x(), p.y(), p.z()};
    auto d2 = [&](size_t k) {
        const double dx = double(x_[k]) - q[0], dy = double(y_[k]) - q[1],
                     dz = double(z_[k]) - q[2];
        return dx * dx + dy * dy + dz * dz;
    };
    best = std::min(best, d2(j));
    const double radius = std::sqrt(best) * (1 + 1e-5) + 1e-30;
    // Beyond ~1.8e19 the tree's float squared distances overflow to +inf: it then picks no point
    // by distance (nearest() falls back to index 0, within() finds nothing). Every point, in
    // double.
    if (!(radius * radius < 0.5 * double(std::numeric_limits<float>::max()))) {
        for (size_t k = 0; k < points_.size(); ++k) best = std::min(best, d2(k));
        return std::sqrt(best);
    }
    for (const size_t k : tree_->within(p, radius)) best = std::min(best, d2(k));
    return std::sqrt(best);
}

NnGrid::Block NnGrid::block(const int64_t c[3]) const {
    Block b;
    for (int a = 0; a < 3; ++a)
        b.b0[a] = std::max<int64_t>(0, c[a] - 1), b.b1[a] = std::min(dims_[a] - 1, c[a] + 1);
    auto add = [&](int64_t iy, int64_t iz) {
        const auto r = row_range(b.b0[0], b.b1[0], iy, iz);
        if (r.first != r.second) b.rows[b.n++] = {iy, iz, r.first, r.second};
    };
    add(c[1], c[2]);  // the query's own row first: a good first minimum prunes the others
    for (int64_t iz = b.b0[2]; iz <= b.b1[2]; ++iz)
        for (int64_t iy = b.b0[1]; iy <= b.b1[1]; ++iy)
            if (iy != c[1] || iz != c[2]) add(iy, iz);
    return b;
}

double NnGrid::nearest(const Vec3f& p, const int64_t c[3], const Block& blk) const {
    const double q[3] = {p.x(), p.y(), p.z()};
    const float* X = x_.data();
    const float* Y = y_.data();
    const float* Z = z_.data();
    // Lower bound on the distance from q to the slab [lo + i h, lo + (i + 1) h] along axis a.
    auto gap = [&](int a, int64_t i) {
        const double s = lo_[a] + double(i) * h_, e = s + h_;
        const double g = std::max(s - q[a], q[a] - e) - slack_;
        return g > 0 ? g : 0.0;
    };
    // Everything outside the block [b0, b1] (within the grid) lies at least this far from q
    // (infinite when the block is the whole grid).
    auto outside = [&](const int64_t b0[3], const int64_t b1[3]) {
        double bound = std::numeric_limits<double>::infinity();
        for (int a = 0; a < 3; ++a) {
            if (b0[a] > 0) bound = std::min(bound, q[a] - (lo_[a] + double(b0[a]) * h_));
            if (b1[a] < dims_[a] - 1)
                bound = std::min(bound, (lo_[a] + double(b1[a] + 1) * h_) - q[a]);
        }
        return std::max(0.0, bound - slack_);
    };
    // The exact double minimum over the points of [b, e) (plus up to 3 after e: real target points
    // or +inf padding, harmless in a minimum over the target) whose float squared distance is at
    // most `keep`.
    double best = std::numeric_limits<double>::infinity();
    auto exact_one = [&](uint32_t k) {
        const double dx = double(X[k]) - q[0], dy = double(Y[k]) - q[1], dz = double(Z[k]) - q[2];
        best = std::min(best, dx * dx + dy * dy + dz * dz);
    };
    auto exact = [&](uint32_t b, uint32_t e, float keep) {
        for (uint32_t k = b; k < e; ++k) {
            const float fx = X[k] - p.x(), fy = Y[k] - p.y(), fz = Z[k] - p.z();
            if (fx * fx + fy * fy + fz * fz <= keep) exact_one(k);
        }
    };

    // Rings 0 and 1, the 3x3x3 block as up to 9 row ranges (the query's row first): the float
    // minimum mf first (4 lanes), then the exact double minimum among the points within float
    // rounding of it (float squared distances are within 3e-7 of the exact ones; 2e-6 is ample).
    int64_t b0[3], b1[3];
    for (int a = 0; a < 3; ++a) b0[a] = blk.b0[a], b1[a] = blk.b1[a];
    std::pair<uint32_t, uint32_t> rows[9];
    int nrows = 0;
    float mf = std::numeric_limits<float>::infinity();
#if defined(__SSE2__)
    const __m128 qx = _mm_set1_ps(p.x()), qy = _mm_set1_ps(p.y()), qz = _mm_set1_ps(p.z());
#endif
    auto float_min = [&](uint32_t b, uint32_t e) {
#if defined(__SSE2__)
        __m128 m = _mm_set1_ps(mf);
        for (uint32_t k = b; k < e; k += 4) {
            const __m128 dx = _mm_sub_ps(_mm_loadu_ps(X + k), qx),
                         dy = _mm_sub_ps(_mm_loadu_ps(Y + k), qy),
                         dz = _mm_sub_ps(_mm_loadu_ps(Z + k), qz);
            m = _mm_min_ps(m, _mm_add_ps(_mm_add_ps(_mm_mul_ps(dx, dx), _mm_mul_ps(dy, dy)),
                                         _mm_mul_ps(dz, dz)));
        }
        m = _mm_min_ps(m, _mm_shuffle_ps(m, m, _MM_SHUFFLE(1, 0, 3, 2)));
        m = _mm_min_ps(m, _mm_shuffle_ps(m, m, _MM_SHUFFLE(2, 3, 0, 1)));
        mf = _mm_cvtss_f32(m);
#else
        for (uint32_t k = b; k < e; ++k) {
            const float dx = X[k] - p.x(), dy = Y[k] - p.y(), dz = Z[k] - p.z();
            mf = std::min(mf, dx * dx + dy * dy + dz * dz);
        }
#endif
    };
    for (int k = 0; k < blk.n; ++k) {
        const Block::Row& row = blk.rows[k];
        const double gy = gap(1, row.iy), gz = gap(2, row.iz);
        // (+1e-30: float squared distances that underflow to 0 must not prune positive gaps.)
        if (gy * gy + gz * gz > double(mf) * (1 + 2e-6) + 1e-30) continue;
        rows[nrows++] = {row.b, row.e};
        float_min(row.b, row.e);
    }
    const float keep = mf * (1 + 2e-6f) + 1e-30f;
#if defined(__SSE2__)
    // The same 4-lane blocks as float_min (so every point it saw), double only where <= keep.
    const __m128 kv = _mm_set1_ps(keep);
    for (int r = 0; r < nrows; ++r)
        for (uint32_t k = rows[r].first; k < rows[r].second; k += 4) {
            const __m128 dx = _mm_sub_ps(_mm_loadu_ps(X + k), qx),
                         dy = _mm_sub_ps(_mm_loadu_ps(Y + k), qy),
                         dz = _mm_sub_ps(_mm_loadu_ps(Z + k), qz);
            const __m128 d2 =
                _mm_add_ps(_mm_add_ps(_mm_mul_ps(dx, dx), _mm_mul_ps(dy, dy)), _mm_mul_ps(dz, dz));
            for (int bits = _mm_movemask_ps(_mm_cmple_ps(d2, kv)); bits != 0; bits &= bits - 1)
                exact_one(k + uint32_t(__builtin_ctz(unsigned(bits))));
        }
#else
    for (int k = 0; k < nrows; ++k) exact(rows[k].first, rows[k].second, keep);
#endif
    double bound = outside(b0, b1);

    // Rings 2 .. kRings (rare: sparse parts of the target): the cells at Chebyshev distance r,
    // each skipped when its box lies at least the best distance away, exact in double.
    const float all = std::numeric_limits<float>::infinity();
    for (int64_t r = 2; bound * bound < best; ++r) {
        if (r > kRings) return far(p, best);
        for (int a = 0; a < 3; ++a)
            b0[a] = std::max<int64_t>(0, c[a] - r), b1[a] = std::min(dims_[a] - 1, c[a] + r);
        for (int64_t iz = b0[2]; iz <= b1[2]; ++iz) {
            const double gz = gap(2, iz);
            if (gz * gz >= best) continue;
            const bool zr = iz == c[2] - r || iz == c[2] + r;
            for (int64_t iy = b0[1]; iy <= b1[1]; ++iy) {
                const double gy = gap(1, iy), gyz = gy * gy + gz * gz;
                if (gyz >= best) continue;
                if (zr || iy == c[1] - r || iy == c[1] + r) {  // the whole row is on the ring
                    for (int64_t ix = b0[0]; ix <= b1[0]; ++ix) {
                        const double gx = gap(0, ix);
                        if (gx * gx + gyz >= best) continue;
                        const auto rr = row_range(ix, ix, iy, iz);
                        exact(rr.first, rr.second, all);
                    }
                } else {  // only the row's two ends
                    for (const int64_t ix : {c[0] - r, c[0] + r}) {
                        if (ix < 0 || ix >= dims_[0]) continue;
                        const double gx = gap(0, ix);
                        if (gx * gx + gyz >= best) continue;
                        const auto rr = row_range(ix, ix, iy, iz);
                        exact(rr.first, rr.second, all);
                    }
                }
            }
        }
        bound = outside(b0, b1);
    }
    return std::sqrt(best);
}

std::vector<double> NnGrid::distances(const std::vector<Vec3f>& queries, int threads) const {
    const size_t n = queries.size();
    std::vector<double> out(n, std::numeric_limits<double>::quiet_NaN());
    // The queries sorted by (row, x) cell (a counting sort by row, then by x): the queries of a
    // cell run together and share its rows; the loop reads a sorted copy, not the input.
    struct Query {
        Vec3f p;
        uint32_t x, row, index;
    };
    const size_t nrow = row_cells_.size() - 1;
    std::vector<uint32_t> first(nrow + 1, 0);
    std::vector<Query> cells;
    cells.reserve(n);
    for (size_t i = 0; i < n; ++i) {
        if (!queries[i].allFinite()) continue;
        int64_t c[3];
        cell_of(queries[i], c);
        const auto row = static_cast<uint32_t>(c[2] * dims_[1] + c[1]);
        cells.push_back({queries[i], static_cast<uint32_t>(c[0]), row, static_cast<uint32_t>(i)});
        ++first[row + 1];
    }
    for (size_t b = 1; b <= nrow; ++b) first[b] += first[b - 1];
    std::vector<Query> sorted(cells.size());
    {
        std::vector<uint32_t> next(first.begin(), first.end() - 1);
        for (const Query& q : cells) sorted[next[q.row]++] = q;
    }
    cells.clear();
    cells.shrink_to_fit();
    for (size_t r = 0; r < nrow; ++r)
        if (first[r + 1] - first[r] > 1)
            std::sort(sorted.begin() + first[r], sorted.begin() + first[r + 1],
                      [](const Query& u, const Query& v) {
                          return u.x < v.x || (u.x == v.x && u.index < v.index);
                      });
    parallel_ranges(sorted.size(), threads_for(sorted.size(), threads, 4096),
                    [&](size_t lo, size_t hi, size_t) {
                        Block blk;
                        uint32_t at_x = UINT32_MAX, at_row = UINT32_MAX;
                        for (size_t k = lo; k < hi; ++k) {
                            const Query& q = sorted[k];
                            const int64_t c[3] = {q.x, q.row % dims_[1], q.row / dims_[1]};
                            if (q.x != at_x || q.row != at_row)  // a new cell: its rows
                                blk = block(c), at_x = q.x, at_row = q.row;
                            out[q.index] = nearest(q.p, c, blk);
                        }
                    });
    return out;
}

}  // namespace pcb
