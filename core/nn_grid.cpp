// Both directional 1-NN distance sets on uniform grids, bitwise equal to the k-d tree path
// (nn_distances over nanoflann trees, Morton-ordered queries each starting from the previous
// answer).
//
// Why the values agree: the tree path reports the double distance to a point of smallest float
// squared distance, which nanoflann computes as ((0 + dx^2) + dy^2) + dz^2; sq_dist below is the
// same expression, so the float values are the same bit for bit. When the smallest value is held
// at one position only (duplicates of a point count as one), any exact search finds that
// position, hence the same double. The grid search is exact: it scans every cell that a box of
// half-width sqrt(best) (widened against rounding) touches, so no point at or below the best
// escapes. Where points at different positions share the smallest value (an exact tie) the tree's
// visiting order decides, so those queries are answered by the tree path itself, replayed in its
// Morton order with its hints and thread split; that tree is built only when some query is tied
// (expected about one query in 10^7 on surface samples; none in the bunny benchmark's). Queries
// whose box spans too many x-rows (far from the target, sparse regions) are scanned brute force;
// grids that cannot be built (non-finite or huge coordinates), too many such queries, or more
// than ~64 rows looked at per query (a sparse target) send the direction to the tree path whole.
// Residual: nanoflann prunes a subtree on a float lower bound that can come out a few ulps above
// the exact one, so it could in principle miss a point within a few ulps of its best and return
// the runner-up; we return the smallest value there. On 14.6 million bunny queries (seeds 1/2 and
// 3/4; 30 thousand, 0.2 and 1 million points a side; 1, 2 and 3 threads) every distance was equal
// bit for bit (a 1e-6 near-tie window sent 1-2 queries a direction to the tree path at 1 million
// points, and they agreed too).
//
// A grid: cells of edge h sized for ~8 points per occupied cell (mean), points sorted by x-row
// (y, z), then by x within a row, so every x-row is one contiguous slot range and a run of cells
// along x one slice of it; a table over the (y, z) rows gives each row's occupied cells. Queries
// run in their own grid's slot order (neighbours follow each other; the previous answer bounds
// the next search), and results are written in that order, then scattered to input order.
#include "core/nn_grid.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <thread>

#include "core/knn.hpp"
#include "core/parallel.hpp"

namespace pcb {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr double kOccupancy = 8.0;  // mean points per occupied cell aimed at
constexpr size_t kMaxRows = 256;    // x-rows a search box may span before the brute-force scan
// Runner-up at most best * (1 + kTie): tied. Without FMA (x86-64's baseline) nothing is contracted
// and our squared distances are nanoflann's bit for bit, so a tie is an equal value; where FMA
// may contract either expression differently, a relative margin covers the difference.
#ifdef __FMA__
constexpr float kTie = 1e-6f;
#else
constexpr float kTie = 0.f;
#endif
constexpr double kHuge = 1e18;  // coordinates beyond this (float squares overflow): tree path

// nanoflann's L2_Simple_Adaptor squared distance in float.
inline float sq_dist(float qx, float qy, float qz, float x, float y, float z) {
    const float dx = qx - x, dy = qy - y, dz = qz - z;
    return dx * dx + dy * dy + dz * dz;
}

struct Grid {
    double origin[3] = {0, 0, 0}, inv_cell = 1, cell = 1, margin = 0;
    uint32_t dims[3] = {1, 1, 1};
    std::vector<uint32_t> row_begin;   // dims[1] * dims[2] + 1: first occupied cell of each row
    std::vector<uint32_t> cell_x;      // x of each occupied cell, ascending within its row
    std::vector<uint32_t> cell_start;  // occupied cells + 1 slot offsets
    std::vector<float> x, y, z;        // points by slot
    std::vector<uint32_t> index;       // slot -> input index

    // Monotone in v (subtraction, a positive scale, floor and clamp all are), so a point inside
    // [lo, hi] along an axis lies in a cell between cell_of(lo) and cell_of(hi).
    uint32_t cell_of(double v, int a) const {
        const double t = std::floor((v - origin[a]) * inv_cell);
        return static_cast<uint32_t>(std::clamp(t, 0.0, static_cast<double>(dims[a] - 1)));
    }
    size_t size() const { return index.size(); }
};

// Sorts pts into g at cell size `cell`; false when the row table would exceed `max_rows`.
bool fill_grid(Grid& g, const std::vector<Vec3f>& pts, const double* ext, double cell,
               size_t max_rows) {
    g.cell = cell, g.inv_cell = 1.0 / cell;
    for (int a = 0; a < 3; ++a)
        g.dims[a] = static_cast<uint32_t>(std::min(ext[a] / cell + 1.0, 2097152.0));
    const size_t rows = static_cast<size_t>(g.dims[1]) * g.dims[2];
    if (rows > max_rows) return false;
    const size_t n = pts.size();
    std::unique_ptr<uint32_t[]> cx(new uint32_t[n]), row(new uint32_t[n]), by_x(new uint32_t[n]);
    for (size_t i = 0; i < n; ++i) {
        cx[i] = g.cell_of(pts[i].x(), 0);
        row[i] = g.cell_of(pts[i].y(), 1) + g.dims[1] * g.cell_of(pts[i].z(), 2);
    }
    // Two stable counting sorts: by x, then by row.
    std::vector<uint32_t> order(n);
    {
        std::vector<uint32_t> count(g.dims[0] + 1, 0);
        for (size_t i = 0; i < n; ++i) ++count[cx[i] + 1];
        for (size_t b = 1; b < count.size(); ++b) count[b] += count[b - 1];
        for (size_t i = 0; i < n; ++i) by_x[count[cx[i]]++] = static_cast<uint32_t>(i);
    }
    std::vector<uint32_t> count(rows + 1, 0);
    for (size_t i = 0; i < n; ++i) ++count[row[i] + 1];
    for (size_t b = 1; b < count.size(); ++b) count[b] += count[b - 1];
    for (size_t k = 0; k < n; ++k) order[count[row[by_x[k]]]++] = by_x[k];
    g.x.resize(n), g.y.resize(n), g.z.resize(n), g.index = std::move(order);
    g.cell_x.clear(), g.cell_start.clear();
    g.row_begin.assign(rows + 1, 0);
    for (size_t s = 0; s < n; ++s) {
        const uint32_t i = g.index[s];
        g.x[s] = pts[i].x(), g.y[s] = pts[i].y(), g.z[s] = pts[i].z();
        if (s == 0 || row[i] != row[g.index[s - 1]] || cx[i] != cx[g.index[s - 1]]) {
            g.cell_x.push_back(cx[i]);
            g.cell_start.push_back(static_cast<uint32_t>(s));
            ++g.row_begin[row[i] + 1];
        }
    }
    g.cell_start.push_back(static_cast<uint32_t>(n));
    for (size_t r = 1; r <= rows; ++r) g.row_begin[r] += g.row_begin[r - 1];
    return true;
}

// A grid over pts, or null when a coordinate is not finite or beyond kHuge.
std::unique_ptr<Grid> build_grid(const std::vector<Vec3f>& pts) {
    double lo[3] = {kHuge, kHuge, kHuge}, hi[3] = {-kHuge, -kHuge, -kHuge}, ext[3];
    for (const auto& p : pts)
        for (int a = 0; a < 3; ++a) {
            const double v = p[a];
            if (!(std::abs(v) < kHuge)) return nullptr;  // NaN fails too
            lo[a] = std::min(lo[a], v), hi[a] = std::max(hi[a], v);
        }
    auto g = std::make_unique<Grid>();
    double ext_max = 0, scale = 0;
    for (int a = 0; a < 3; ++a) {
        g->origin[a] = lo[a], ext[a] = hi[a] - lo[a];
        ext_max = std::max(ext_max, ext[a]);
        scale = std::max({scale, std::abs(lo[a]), std::abs(hi[a])});
    }
    g->margin = 1e-12 * scale;  // covers the double rounding of q -+ w below
    const size_t n = pts.size(), max_rows = 4 * n + 4096;
    if (!(ext_max > 0)) {
        fill_grid(*g, pts, ext, 1.0, max_rows);
        return g;
    }
    // The cell size: mean occupancy kOccupancy, aimed at on a 1/16 subsample first (at 4x the
    // cell, the same occupancy on a surface), then checked on the whole cloud.
    const double min_cell = ext_max / 1048576.0;
    double cell = std::max(ext_max * std::sqrt(kOccupancy / static_cast<double>(n)), min_cell);
    if (n >= 65536) {
        const size_t stride = 16, m = n / stride;
        std::vector<uint64_t> keys(m);
        double sub = 4 * cell;
        for (int iter = 0; iter < 6; ++iter) {
            const double inv = 1.0 / sub;
            for (size_t k = 0; k < m; ++k) {
                uint64_t key = 0;
                for (int a = 0; a < 3; ++a)
                    key = key * 2097152 + static_cast<uint64_t>(std::min(
                                              (pts[k * stride][a] - lo[a]) * inv, 2097151.0));
                keys[k] = key;
            }
            std::sort(keys.begin(), keys.end());
            const double occ =
                static_cast<double>(m) /
                static_cast<double>(std::unique(keys.begin(), keys.end()) - keys.begin());
            if (occ > 0.7 * kOccupancy && occ < 1.4 * kOccupancy) break;
            sub *= std::clamp(std::sqrt(kOccupancy / occ), 1.0 / 16, 4.0);
        }
        cell = std::max(sub / 4, min_cell);
    }
    for (int iter = 0;; ++iter) {
        while (!fill_grid(*g, pts, ext, cell, max_rows)) cell *= 1.5;
        const double occ = static_cast<double>(n) / static_cast<double>(g->cell_x.size());
        if (iter == 5 || (occ > 0.5 * kOccupancy && occ < 2 * kOccupancy)) break;
        cell = std::max(cell * std::clamp(std::sqrt(kOccupancy / occ), 1.0 / 16, 4.0), min_cell);
    }
    return g;
}

struct Best {
    float sq;
    uint32_t slot;
    float second;  // smallest squared distance, up to sq * (1 + kTie), of a point at other
                   // coordinates than `slot` (else larger)
};

// Only points within best * (1 + kTie) can change the best or the tie decision: one rarely taken
// branch.
inline void scan(const Grid& g, uint32_t a, uint32_t b, float qx, float qy, float qz, Best& r) {
    for (uint32_t s = a; s < b; ++s) {
        const float d = sq_dist(qx, qy, qz, g.x[s], g.y[s], g.z[s]);
        if (d <= r.sq * (1.0f + kTie)) {
            if (d < r.sq) {
                r.second = r.sq, r.sq = d, r.slot = s;
            } else if (d < r.second &&
                       (g.x[s] != g.x[r.slot] || g.y[s] != g.y[r.slot] || g.z[s] != g.z[r.slot])) {
                r.second = d;
            }
        }
    }
}

// Scans the occupied cells x0..x1 of row (y, z).
inline void scan_row(const Grid& g, uint32_t y, uint32_t z, uint32_t x0, uint32_t x1, float qx,
                     float qy, float qz, Best& r) {
    const size_t row = y + static_cast<size_t>(g.dims[1]) * z;
    const uint32_t* first = g.cell_x.data() + g.row_begin[row];
    const uint32_t* last = g.cell_x.data() + g.row_begin[row + 1];
    if (first == last) return;
    const uint32_t *a, *b;
    if (last - first <= 8) {
        a = first;
        while (a != last && *a < x0) ++a;
        b = a;
        while (b != last && *b <= x1) ++b;
    } else {
        a = std::lower_bound(first, last, x0);
        b = std::upper_bound(a, last, x1);
    }
    if (a != b)
        scan(g, g.cell_start[a - g.cell_x.data()], g.cell_start[b - g.cell_x.data()], qx, qy, qz,
             r);
}

// Exact nearest slot of q starting from slot `hint`; false when the search box spans more than
// kMaxRows rows (the caller scans brute force). Adds the rows looked at to `rows`.
bool grid_nearest(const Grid& g, float qx, float qy, float qz, uint32_t hint, Best& r,
                  size_t& rows) {
    r = {sq_dist(qx, qy, qz, g.x[hint], g.y[hint], g.z[hint]), hint, kInf};
    const uint32_t cx = g.cell_of(qx, 0), cy = g.cell_of(qy, 1), cz = g.cell_of(qz, 2);
    scan_row(g, cy, cz, cx, cx, qx, qy, qz, r);
    if (static_cast<double>(r.sq) > g.cell * g.cell) {  // far hint, empty or sparse cell
        for (uint32_t z = cz > 0 ? cz - 1 : 0; z <= std::min(cz + 1, g.dims[2] - 1); ++z)
            for (uint32_t y = cy > 0 ? cy - 1 : 0; y <= std::min(cy + 1, g.dims[1] - 1); ++y)
                scan_row(g, y, z, cx > 0 ? cx - 1 : 0, std::min(cx + 1, g.dims[0] - 1), qx, qy, qz,
                         r);
    }
    // Every point with a float squared distance up to r.sq * (1 + 1e-5) lies within w.
    const double w = std::sqrt(static_cast<double>(r.sq)) * (1.0 + 1e-5) + g.margin;
    const uint32_t x0 = g.cell_of(qx - w, 0), x1 = g.cell_of(qx + w, 0);
    const uint32_t y0 = g.cell_of(qy - w, 1), y1 = g.cell_of(qy + w, 1);
    const uint32_t z0 = g.cell_of(qz - w, 2), z1 = g.cell_of(qz + w, 2);
    const size_t box_rows = static_cast<size_t>(y1 - y0 + 1) * (z1 - z0 + 1);
    rows += box_rows;
    if (box_rows > kMaxRows) return false;
    for (uint32_t z = z0; z <= z1; ++z)
        for (uint32_t y = y0; y <= y1; ++y) scan_row(g, y, z, x0, x1, qx, qy, qz, r);
    return true;
}

inline bool tied(const Best& r) { return r.second <= r.sq * (1.0f + kTie); }

// nn_distances(queries, KdTree(target), threads) for the queries in `tied` (input indices),
// given every other query's answer in `answer` (target input indices): the tree path's Morton
// order, thread split and hints, replayed for those queries only.
void tree_path_for(const std::vector<Vec3f>& queries, const std::vector<Vec3f>& target, int threads,
                   std::vector<uint32_t> tied_queries, std::vector<uint32_t>& answer,
                   std::vector<double>& out) {
    if (tied_queries.empty()) return;
    const KdTree tree(target);
    const std::vector<uint32_t> order = curve_order_of(queries);
    const size_t n = queries.size();
    std::vector<uint32_t> rank(n);
    for (size_t k = 0; k < n; ++k) rank[order[k]] = static_cast<uint32_t>(k);
    std::sort(tied_queries.begin(), tied_queries.end(),
              [&](uint32_t a, uint32_t b) { return rank[a] < rank[b]; });
    const size_t parts = static_cast<size_t>(threads_for(n, threads, 1024));
    for (const uint32_t i : tied_queries) {
        const size_t k = rank[i];
        bool first = false;
        for (size_t t = 0; t < parts; ++t) first = first || n * t / parts == k;
        const size_t hint = first ? tree.nearest(queries[i]) : answer[order[k - 1]];
        answer[i] = static_cast<uint32_t>(tree.nearest_from(queries[i], hint));
        out[i] = (queries[i].cast<double>() - target[answer[i]].cast<double>()).norm();
    }
}

// The distance reported for query coordinates q and target coordinates t: the tree path's
// expression (Eigen, double) on the same floats.
inline double reported(float qx, float qy, float qz, float tx, float ty, float tz) {
    return (Vec3f(qx, qy, qz).cast<double>() - Vec3f(tx, ty, tz).cast<double>()).norm();
}

// d(q, target) for every query, on the grids; false (out untouched) when the direction should
// take the tree path whole. Results go out in query slot order first (sequential writes), then
// to input order in one pass.
bool grid_distances(const std::vector<Vec3f>& queries, const Grid& qg,
                    const std::vector<Vec3f>& target, const Grid& tg, int threads,
                    std::vector<double>& out) {
    const size_t n = queries.size();
    const int parts = threads_for(n, threads, 1024);
    std::unique_ptr<double[]> dist(new double[n]);
    std::unique_ptr<uint32_t[]> found(new uint32_t[n]);  // target slot of each query slot
    std::vector<std::vector<uint32_t>> far(static_cast<size_t>(parts)),
        ties(static_cast<size_t>(parts));  // query slots
    // Rows looked at beyond a budget of 64 a query (sparse targets, far queries): the tree path.
    std::vector<char> over_budget(static_cast<size_t>(parts), 0);
    parallel_ranges(n, parts, [&](size_t lo, size_t hi, size_t part) {
        uint32_t hint = 0;
        Best r;
        size_t rows = 0;
        const size_t budget = 64 * (hi - lo) + (size_t{1} << 20);
        for (size_t s = lo; s < hi; ++s) {
            const float qx = qg.x[s], qy = qg.y[s], qz = qg.z[s];
            if (rows > budget) {
                over_budget[part] = 1;
                return;
            }
            if (!grid_nearest(tg, qx, qy, qz, hint, r, rows)) {
                far[part].push_back(static_cast<uint32_t>(s));
                continue;
            }
            hint = r.slot;
            if (tied(r)) ties[part].push_back(static_cast<uint32_t>(s));
            found[s] = r.slot;
            dist[s] = reported(qx, qy, qz, tg.x[r.slot], tg.y[r.slot], tg.z[r.slot]);
        }
    });
    if (std::find(over_budget.begin(), over_budget.end(), 1) != over_budget.end()) return false;
    std::vector<uint32_t> far_all, tied_all;
    for (size_t p = 0; p < far.size(); ++p) {
        far_all.insert(far_all.end(), far[p].begin(), far[p].end());
        tied_all.insert(tied_all.end(), ties[p].begin(), ties[p].end());
    }
    // A brute-force scan costs |target| distances: allow about 32 per query overall.
    if (far_all.size() > (32 * n + (size_t{1} << 22)) / tg.size()) return false;
    for (const uint32_t s : far_all) {
        const float qx = qg.x[s], qy = qg.y[s], qz = qg.z[s];
        Best r{sq_dist(qx, qy, qz, tg.x[0], tg.y[0], tg.z[0]), 0, kInf};
        scan(tg, 0, static_cast<uint32_t>(tg.size()), qx, qy, qz, r);
        if (tied(r)) tied_all.push_back(s);
        found[s] = r.slot;
        dist[s] = reported(qx, qy, qz, tg.x[r.slot], tg.y[r.slot], tg.z[r.slot]);
    }
    out.resize(n);
    for (size_t s = 0; s < n; ++s) out[qg.index[s]] = dist[s];
    if (tied_all.empty()) return true;
    std::vector<uint32_t> answer(n), tied_queries;
    for (size_t s = 0; s < n; ++s) answer[qg.index[s]] = tg.index[found[s]];
    for (const uint32_t s : tied_all) tied_queries.push_back(qg.index[s]);
    tree_path_for(queries, target, threads, std::move(tied_queries), answer, out);
    return true;
}

}  // namespace

void two_way_nn_distances(const std::vector<Vec3f>& p, const std::vector<Vec3f>& g, int threads,
                          std::vector<double>& p_to_g, std::vector<double>& g_to_p) {
    std::unique_ptr<Grid> pg, gg;
    if (p.empty() || g.empty()) {  // the tree path's error (KdTree throws on an empty set)
        const KdTree g_tree(g), p_tree(p);
    }
    if (threads >= 2) {  // the two grids are independent: build them side by side
        std::thread other([&] { gg = build_grid(g); });
        pg = build_grid(p);
        other.join();
    } else {
        gg = build_grid(g);
        pg = build_grid(p);
    }
    const bool pg_done = pg && gg && grid_distances(p, *pg, g, *gg, threads, p_to_g);
    const bool gp_done = pg && gg && grid_distances(g, *gg, p, *pg, threads, g_to_p);
    if (pg_done && gp_done) return;
    pg.reset(), gg.reset();
    const KdTree g_tree(g), p_tree(p);
    if (!pg_done) p_to_g = nn_distances(p, g_tree, threads, &p_tree);
    if (!gp_done) g_to_p = nn_distances(g, p_tree, threads, &g_tree);
}

}  // namespace pcb
