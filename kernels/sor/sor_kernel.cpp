// Exact kNN for SOR's k ~ 50 (contract in sor_kernel.hpp). Finite points are sorted by the
// cell of a uniform grid (x fastest), so a row of cells along x is one contiguous slot range; the
// cell size is tuned so that the median point's cell holds ~0.6 (k+1) points. A query scans the
// 27 cells around its own: its k+1 smallest squared distances are exact when the largest lies
// below the squared distance from the query to the block's faces (no point outside can be
// nearer). The queries that fail the test (sparse regions, outliers), and those of cells whose
// block holds far too many points (a box stretched by a stray point), go to a nanoflann k-d tree
// built only when needed, its pruning bound widened against float rounding: exact as well.
#include "kernels/sor/sor_kernel.hpp"

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <limits>
#include <nanoflann.hpp>
#include <optional>
#include <string>
#include <thread>

#include "core/error.hpp"

namespace pcb::sor {
namespace {

constexpr int kBuckets = 256;  // histogram selection of the k+1 smallest squared distances
constexpr float kInf = std::numeric_limits<float>::infinity();
using Cell = std::array<int64_t, 3>;

struct Grid {
    double origin[3] = {0, 0, 0}, cell = 1, margin = 0;
    int64_t dims[3] = {1, 1, 1};
    std::vector<float> x, y, z;    // finite points sorted by cell key
    std::vector<uint32_t> index;   // sorted slot -> input index
    std::vector<uint64_t> keys;    // occupied cells, ascending
    std::vector<uint32_t> starts;  // keys.size() + 1 slot offsets

    uint64_t key(int64_t ix, int64_t iy, int64_t iz) const {
        return static_cast<uint64_t>(ix + dims[0] * (iy + dims[1] * iz));
    }
    Cell coords(uint64_t k) const {
        const auto v = static_cast<int64_t>(k);
        return {v % dims[0], (v / dims[0]) % dims[1], v / (dims[0] * dims[1])};
    }
    int64_t cell_of(double v, int axis) const {
        const auto i = static_cast<int64_t>(std::floor((v - origin[axis]) / cell));
        return std::clamp<int64_t>(i, 0, dims[axis] - 1);
    }
    template <class Fn>  // fn(first, last) over the slots of the occupied cells keyed [lo, hi]
    void range(uint64_t lo, uint64_t hi, Fn&& fn) const {
        const auto a = std::lower_bound(keys.begin(), keys.end(), lo);
        const auto b = std::upper_bound(a, keys.end(), hi);
        if (a != b) fn(starts[a - keys.begin()], starts[b - keys.begin()]);
    }
};

// The occupied cells within Chebyshev distance 1 of c, as up to 9 x-row slot ranges.
template <class Fn>
void for_each_block_range(const Grid& g, const Cell& c, Fn&& fn) {
    const int64_t x0 = std::max<int64_t>(c[0] - 1, 0), x1 = std::min(c[0] + 1, g.dims[0] - 1);
    for (int64_t iz = std::max<int64_t>(c[2] - 1, 0); iz <= std::min(c[2] + 1, g.dims[2] - 1); ++iz)
        for (int64_t iy = std::max<int64_t>(c[1] - 1, 0); iy <= std::min(c[1] + 1, g.dims[1] - 1);
             ++iy)
            g.range(g.key(x0, iy, iz), g.key(x1, iy, iz), fn);
}

// Squared distance from q to the faces of the 27-cell block around c, less a rounding margin
// and rounded down to float: a point outside the block has a float squared distance above it.
// +inf when the block reaches the grid's edge on every side (it holds every point).
float block_bound_sq(const Grid& g, const float* q, const Cell& c) {
    double b = std::numeric_limits<double>::infinity();
    for (int a = 0; a < 3; ++a) {
        if (c[a] > 1) b = std::min(b, q[a] - (g.origin[a] + (c[a] - 1) * g.cell));
        if (c[a] + 2 < g.dims[a]) b = std::min(b, g.origin[a] + (c[a] + 2) * g.cell - q[a]);
    }
    if (std::isinf(b)) return kInf;
    b -= g.margin;
    if (b <= 0) return 0.f;
    const double b2 = b * b * (1.0 - 1e-6);  // float squared distances err by < 3e-7 relative
    const auto f = static_cast<float>(b2);
    return static_cast<double>(f) > b2 ? std::nextafter(f, 0.f) : f;
}

// Median over points of their cell's point count at cell size `cell`, from a strided sample of
// at most 65536 points scaled to the whole cloud (a median: duplicates and outliers move it
// little).
double occupancy(const std::vector<Vec3f>& pts, const std::vector<uint32_t>& fin, Grid& g,
                 double cell, const double* extent) {
    g.cell = cell;
    for (int a = 0; a < 3; ++a) g.dims[a] = static_cast<int64_t>(extent[a] / cell) + 1;
    const size_t n = fin.size(), m = std::min<size_t>(n, 65536);
    std::vector<uint64_t> keys(m);
    for (size_t i = 0; i < m; ++i) {
        const Vec3f& p = pts[fin[i * n / m]];
        keys[i] = g.key(g.cell_of(p.x(), 0), g.cell_of(p.y(), 1), g.cell_of(p.z(), 2));
    }
    std::sort(keys.begin(), keys.end());
    std::vector<size_t> runs;
    for (size_t i = 0, j = 0; i < m; i = j) {
        while (j < m && keys[j] == keys[i]) ++j;
        runs.push_back(j - i);
    }
    std::sort(runs.begin(), runs.end());
    size_t seen = 0, median = 1;
    for (size_t r : runs)
        if ((seen += r) * 2 >= m) {
            median = r;
            break;
        }
    const double scale = m < 2 ? 1.0 : static_cast<double>(n - 1) / static_cast<double>(m - 1);
    return 1.0 + static_cast<double>(median - 1) * scale;
}

// Cell size giving a median occupancy of ~0.6 (k+1): Newton-like steps on log occupancy vs
// log cell size, the slope (the cloud's local dimension, 1..3) estimated from the last two.
void choose_cell(const std::vector<Vec3f>& pts, const std::vector<uint32_t>& fin, int k,
                 const double* extent, Grid& g) {
    const double ext = std::max({extent[0], extent[1], extent[2]});
    const double lo = ext / 1048576.0, target = 0.6 * (k + 1);
    double s = ext * std::cbrt(target / static_cast<double>(fin.size())), prev_s = 0, prev_m = 0;
    for (int iter = 0; iter < 5; ++iter) {
        s = std::clamp(s, lo, ext);
        const double m = occupancy(pts, fin, g, s, extent);
        if (m > 0.75 * target && m < 1.33 * target) break;
        double dim = 2.0;
        if (prev_s > 0 && prev_s != s && m != prev_m) {
            const double slope = std::log(prev_m / m) / std::log(prev_s / s);
            if (std::isfinite(slope)) dim = std::clamp(slope, 1.0, 3.0);
        }
        prev_s = s, prev_m = m;
        s *= std::pow(target / m, 1.0 / dim);
    }
    occupancy(pts, fin, g, std::clamp(s, lo, ext), extent);
}

// LSD radix sort of (key, payload) pairs, 11 bits per pass; stable, so ties keep input order.
void radix_sort(std::vector<uint64_t>& key, std::vector<uint32_t>& val, uint64_t max_key) {
    std::vector<uint64_t> k2(key.size());
    std::vector<uint32_t> v2(val.size());
    for (int shift = 0; shift < 64 && (max_key >> shift) != 0; shift += 11) {
        std::vector<size_t> count(2049, 0);
        for (uint64_t k : key) ++count[((k >> shift) & 2047) + 1];
        for (size_t b = 1; b < count.size(); ++b) count[b] += count[b - 1];
        for (size_t i = 0; i < key.size(); ++i) {
            const size_t to = count[(key[i] >> shift) & 2047]++;
            k2[to] = key[i], v2[to] = val[i];
        }
        key.swap(k2), val.swap(v2);
    }
}

Grid build_grid(const std::vector<Vec3f>& pts, int k) {
    Grid g;
    std::vector<uint32_t> fin;
    double lo[3] = {kInf, kInf, kInf}, hi[3] = {-kInf, -kInf, -kInf}, extent[3];
    for (size_t i = 0; i < pts.size(); ++i) {
        if (!pts[i].allFinite()) continue;
        fin.push_back(static_cast<uint32_t>(i));
        for (int a = 0; a < 3; ++a)
            lo[a] = std::min<double>(lo[a], pts[i][a]), hi[a] = std::max<double>(hi[a], pts[i][a]);
    }
    double scale = 0;
    for (int a = 0; a < 3; ++a) {
        g.origin[a] = lo[a], extent[a] = hi[a] - lo[a];
        scale = std::max({scale, std::abs(lo[a]), std::abs(hi[a])});
    }
    if (std::max({extent[0], extent[1], extent[2]}) > 0) choose_cell(pts, fin, k, extent, g);
    g.margin = 1e-12 * scale;  // covers the double rounding of cell_of vs the block faces
    // Within a cell, points go in Morton order of their 8^3 sub-cells (a first, stable pass):
    // consecutive queries lie close together, which tightens the selection range below.
    std::vector<uint64_t> key(fin.size());
    for (size_t i = 0; i < fin.size(); ++i) {
        key[i] = 0;
        for (int a = 0; a < 3; ++a) {
            const double t = (pts[fin[i]][a] - g.origin[a]) / g.cell;
            const auto sub =
                std::clamp<int64_t>(static_cast<int64_t>((t - std::floor(t)) * 8), 0, 7);
            for (int bit = 0; bit < 3; ++bit)
                key[i] |= static_cast<uint64_t>((sub >> bit) & 1) << (3 * bit + a);
        }
    }
    radix_sort(key, fin, 511);
    for (size_t i = 0; i < fin.size(); ++i) {
        const Vec3f& p = pts[fin[i]];
        key[i] = g.key(g.cell_of(p.x(), 0), g.cell_of(p.y(), 1), g.cell_of(p.z(), 2));
    }
    radix_sort(key, fin, g.key(g.dims[0] - 1, g.dims[1] - 1, g.dims[2] - 1));
    g.index = std::move(fin);
    for (size_t i = 0; i < key.size(); ++i) {
        const Vec3f& p = pts[g.index[i]];
        g.x.push_back(p.x()), g.y.push_back(p.y()), g.z.push_back(p.z());
        if (i == 0 || key[i] != key[i - 1])
            g.keys.push_back(key[i]), g.starts.push_back(static_cast<uint32_t>(i));
    }
    g.starts.push_back(static_cast<uint32_t>(key.size()));
    return g;
}

struct Scratch {
    std::vector<float> sq, in, out, heap;
    std::vector<uint16_t> bucket;
    std::vector<std::pair<uint32_t, uint32_t>> ranges;
    std::array<uint32_t, kBuckets + 1> hist{}, off{};
    // Slots the 27-cell block could not certify, with an upper bound of their (k+1)-th smallest
    // squared distance (that of the block's points; +inf when the block has fewer).
    std::vector<std::pair<uint32_t, float>> failed;
};

// The `need` smallest of s.sq[0, m) sorted ascending into s.out, when at least `need` of them
// lie below range_sq (else false): those below are compacted, histogrammed over [0, range_sq),
// the buckets up to the one holding the need-th scattered (a counting sort), and that nearly
// sorted prefix insertion-sorted.
bool smallest_below(Scratch& s, size_t m, size_t need, float range_sq) {
    size_t n = 0;
    for (size_t j = 0; j < m; ++j) s.in[n] = s.sq[j], n += s.sq[j] < range_sq ? 1 : 0;
    if (n < need) return false;
    const float scale = std::min(static_cast<float>(kBuckets) / range_sq, 1e30f);
    for (size_t j = 0; j < n; ++j)
        s.bucket[j] = static_cast<uint16_t>(std::min(s.in[j] * scale, kBuckets - 1.f));
    s.hist.fill(0);
    for (size_t j = 0; j < n; ++j) ++s.hist[s.bucket[j]];
    uint32_t cum = 0;
    int last = 0;
    for (; cum + s.hist[last] < need; ++last) cum += s.hist[last];
    cum += s.hist[last];
    for (int b = 0, at = 0; b <= last; ++b) s.off[b] = at, at += s.hist[b];
    for (size_t j = 0; j < n; ++j) {  // buckets past `last` go to a trash slot
        const uint16_t b = s.bucket[j];
        const bool keep = b <= last;
        s.out[keep ? s.off[b] : cum] = s.in[j];
        s.off[b] += keep ? 1 : 0;
    }
    if (cum > 8 * need) {  // a crowded last bucket (a range far above the need-th)
        std::sort(s.out.begin(), s.out.begin() + cum);
        return true;
    }
    for (uint32_t i = 1; i < cum; ++i) {
        const float v = s.out[i];
        uint32_t j = i;
        for (; j > 0 && s.out[j - 1] > v; --j) s.out[j] = s.out[j - 1];
        s.out[j] = v;
    }
    return true;
}

// PCL: dist_sum += sqrt(nn_dists[j]) for j = 1..k in ascending order, in double, / k, to float.
float average(const float* sorted, size_t need) {
    double sum = 0;
    for (size_t j = 1; j < need; ++j) sum += std::sqrt(static_cast<double>(sorted[j]));
    return static_cast<float>(sum / static_cast<double>(need - 1));
}

// Squared distances from slot `q` to the block's candidates (s.ranges) into s.sq, as FLANN's
// L2_Simple<float> computes them: ((dx*dx + dy*dy) + dz*dz), dx = query - point.
size_t block_sq(const Grid& g, uint32_t q, Scratch& s) {
    const float qx = g.x[q], qy = g.y[q], qz = g.z[q];
    const float *x = g.x.data(), *y = g.y.data(), *z = g.z.data();
    float* dst = s.sq.data();
    for (const auto& [a, b] : s.ranges) {
        for (uint32_t j = a; j < b; ++j) {
            const float dx = qx - x[j], dy = qy - y[j], dz = qz - z[j];
            dst[j - a] = (dx * dx + dy * dy) + dz * dz;
        }
        dst += b - a;
    }
    return static_cast<size_t>(dst - s.sq.data());
}

// One query on the 27-cell block (s.ranges): d when certified; otherwise the slot goes to
// s.failed with the block's need-th smallest squared distance (+inf when it has fewer points).
// `prev` (r_(k+1) and position of this cell's last certified query, r < 0 when none): its k+1
// neighbours lie in the same block within r + |q - prev| of q, a tighter selection range that
// stays exact (the range never exceeds the block bound).
std::optional<float> block_mean(const Grid& g, uint32_t slot, const Cell& c, size_t need,
                                Scratch& s, std::array<float, 4>& prev) {
    const size_t m = block_sq(g, slot, s);
    const float q[3] = {g.x[slot], g.y[slot], g.z[slot]};
    float bound = block_bound_sq(g, q, c);
    if (std::isinf(bound)) {  // the block holds every point: anything above the max
        const float top = *std::max_element(s.sq.begin(), s.sq.begin() + m);
        bound = top > 0 ? std::max(top * 1.001f, std::nextafter(top, kInf)) : 1.f;
    }
    float range = bound;
    if (prev[0] >= 0) {
        const double r = prev[0] + std::hypot(q[0] - prev[1], q[1] - prev[2], q[2] - prev[3]);
        range = std::min(range, static_cast<float>(r * r * 1.0001));
    }
    if (smallest_below(s, m, need, range) || (range < bound && smallest_below(s, m, need, bound))) {
        prev = {std::sqrt(s.out[need - 1]), q[0], q[1], q[2]};
        return average(s.out.data(), need);
    }
    float top = kInf;
    if (m >= need) {
        std::nth_element(s.sq.begin(), s.sq.begin() + (need - 1), s.sq.begin() + m);
        top = s.sq[need - 1];
    }
    s.failed.emplace_back(slot, top);
    return std::nullopt;
}

// The 27-cell path for the flagged points of one cell.
void process_cell(const Grid& g, size_t cell, size_t need, const uint8_t* only, float* d,
                  Scratch& s) {
    const uint32_t first = g.starts[cell], last = g.starts[cell + 1];
    auto flagged = [&](uint32_t slot) { return !only || only[g.index[slot]]; };
    bool any = false;
    for (uint32_t slot = first; slot < last && !any; ++slot) any = flagged(slot);
    if (!any) return;
    s.ranges.clear();
    size_t total = 0;
    const Cell c = g.coords(g.keys[cell]);
    for_each_block_range(
        g, c, [&](uint32_t a, uint32_t b) { s.ranges.emplace_back(a, b), total += b - a; });
    if (total > 64 * need + 4096) {  // cells far too coarse here (a huge box): the tree is faster
        for (uint32_t slot = first; slot < last; ++slot)
            if (flagged(slot)) s.failed.emplace_back(slot, kInf);
        return;
    }
    if (s.sq.size() < total)
        s.sq.resize(total), s.in.resize(total), s.bucket.resize(total), s.out.resize(total + 1);
    std::array<float, 4> prev = {-1.f, 0.f, 0.f, 0.f};
    for (uint32_t slot = first; slot < last; ++slot)
        if (flagged(slot))
            if (const auto mean = block_mean(g, slot, c, need, s, prev)) d[g.index[slot]] = *mean;
}

// nanoflann over the grid's sorted points, for the queries the block could not certify.
struct SlotAdaptor {
    const Grid& g;
    size_t kdtree_get_point_count() const { return g.x.size(); }
    float kdtree_get_pt(uint32_t i, size_t dim) const {
        return dim == 0 ? g.x[i] : dim == 1 ? g.y[i] : g.z[i];
    }
    template <class Box>
    bool kdtree_get_bbox(Box&) const {
        return false;
    }
};
using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, SlotAdaptor>,
                                                 SlotAdaptor, 3, uint32_t>;

// The k+1 smallest squared distances (nanoflann's, computed as ours) in a max-heap. worstDist()
// is widened by 1e-4 relative, far above the float rounding of nanoflann's pruning bounds, so no
// point nearer than the heap's top is pruned: the result is exact (ties do not change the sum).
struct HeapResult {
    std::vector<float>& heap;
    size_t need;
    float limit;  // known upper bound of the (k+1)-th smallest: prunes before the heap is full
    bool addPoint(float sq, uint32_t) {
        if (heap.size() < need) {
            heap.push_back(sq), std::push_heap(heap.begin(), heap.end());
        } else if (sq < heap.front()) {
            std::pop_heap(heap.begin(), heap.end());
            heap.back() = sq, std::push_heap(heap.begin(), heap.end());
        }
        return true;
    }
    float worstDist() const { return (heap.size() < need ? limit : heap.front()) * (1.f + 1e-4f); }
    bool full() const { return heap.size() == need; }
};

float tree_mean(const Grid& g, const Tree& tree, uint32_t slot, float limit, size_t need,
                Scratch& s) {
    s.heap.clear();
    HeapResult result{s.heap, need, limit};
    const float q[3] = {g.x[slot], g.y[slot], g.z[slot]};
    tree.findNeighbors(result, q, nanoflann::SearchParams());
    std::sort_heap(s.heap.begin(), s.heap.end());
    return average(s.heap.data(), need);
}

// Runs work(scratch) on `threads` threads (the caller's one included).
template <class Work>
std::vector<Scratch> run_workers(int threads, Work work) {
    std::vector<Scratch> scratch(static_cast<size_t>(std::max(threads, 1)));
    std::vector<std::thread> pool;
    for (size_t t = 1; t < scratch.size(); ++t) pool.emplace_back(work, std::ref(scratch[t]));
    work(scratch[0]);
    for (auto& t : pool) t.join();
    return scratch;
}

}  // namespace

std::vector<float> mean_knn_distances(const std::vector<Vec3f>& points, int k, int threads,
                                      const std::vector<uint8_t>* only) {
    if (k < 1 || static_cast<size_t>(k) >= count_finite(points))
        throw Error("sor kernel: k = " + std::to_string(k) + " needs at least k + 1 finite points");
    if (only && only->size() != points.size())
        throw Error("sor kernel: one flag per point expected");
    if (points.size() > std::numeric_limits<uint32_t>::max())
        throw Error("sor kernel: more than 2^32 - 1 points");
    const Grid g = build_grid(points, k);
    std::vector<float> d(points.size(), 0.f);
    const uint8_t* flags = only ? only->data() : nullptr;
    const size_t need = static_cast<size_t>(k) + 1, cells = g.keys.size();
    std::atomic<size_t> next{0};
    constexpr size_t kChunk = 32;  // cells per work item
    std::vector<std::pair<uint32_t, float>> failed;
    for (auto& s : run_workers(threads, [&](Scratch& s) {
             for (size_t c0; (c0 = next.fetch_add(kChunk)) < cells;)
                 for (size_t c = c0; c < std::min(c0 + kChunk, cells); ++c)
                     process_cell(g, c, need, flags, d.data(), s);
         }))
        failed.insert(failed.end(), s.failed.begin(), s.failed.end());
    if (failed.empty()) return d;
    const SlotAdaptor adaptor{g};
    const Tree tree(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(16));
    next = 0;
    run_workers(threads, [&](Scratch& s) {
        for (size_t i; (i = next.fetch_add(1)) < failed.size();)
            d[g.index[failed[i].first]] =
                tree_mean(g, tree, failed[i].first, failed[i].second, need, s);
    });
    return d;
}

}  // namespace pcb::sor
