// voxel_grid: our voxel-grid downsampler, with the semantics of PCL 1.13's VoxelGrid
// (filters/impl/voxel_grid.hpp) and written for speed. Cells are world-aligned cubes of edge
// leaf_m, assigned in float exactly as PCL does (inv = 1.f / leaf, min_b = floor(min * inv),
// ijk = int(floor(p * inv) - float(min_b)), so points on a cell boundary land where PCL puts
// them); voxels with fewer than min_points points are dropped; the output holds one point per
// kept voxel in voxel-index order (x fastest, then y, then z), the same order as PCL's.
// Centroids: mean position; mean normal renormalised to unit length (PCL's AccumulatorNormal;
// a zero sum stays zero); colour channels int(float(sum) / float(n)), truncated like PCL's
// AccumulatorRGBA; mean intensity. Sums are in double (colours in integers), in input order
// within each voxel, so the result does not depend on ctx.threads; PCL sums in float in its
// sort order, so centroids agree with voxel_grid_pcl to ~1e-7 for unit-scale clouds.
// Non-finite points are ignored (PCL does so for non-dense clouds). Where PCL would print a
// warning and return the input unchanged (the voxel count overflows int32), this throws.
// @note PCL's int32 voxel index can wrap when the per-axis counts multiply past 2^32 even though
// its overflow check passed (the check rounds the extent down); our 64-bit keys do not wrap.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <thread>
#include <type_traits>

#include "core/error.hpp"
#include "core/parallel.hpp"
#include "core/registry.hpp"

namespace pcb {
namespace {

constexpr uint64_t kNone = std::numeric_limits<uint64_t>::max();  // a non-finite point

// Branch-free (a per-point branch here is unpredictable): the sum is 0 unless a coordinate is
// NaN or infinite.
inline bool finite(const Vec3f& p) {
    return (p.x() - p.x()) + (p.y() - p.y()) + (p.z() - p.z()) == 0.f;
}

struct Grid {
    float inv = 0.f;
    Vec3f min_b = Vec3f::Zero();   // PCL's min_b_, as the float it subtracts
    Vec3f inside = Vec3f::Zero();  // a point in the grid, stands in for non-finite ones
    uint64_t mul1 = 0, mul2 = 0, cells = 0;
};

std::array<Vec3f, 2> finite_bounds(const std::vector<Vec3f>& pts, int threads) {
    const Vec3f big = Vec3f::Constant(std::numeric_limits<float>::max());
    std::vector<std::array<Vec3f, 2>> part(static_cast<size_t>(std::max(1, threads)), {big, -big});
    parallel_ranges(pts.size(), threads, [&](size_t lo, size_t hi, size_t t) {
        Vec3f mn = big, mx = -big;
        for (size_t i = lo; i < hi; ++i) {
            const bool ok = finite(pts[i]);
            mn = mn.cwiseMin(ok ? pts[i] : big), mx = mx.cwiseMax(ok ? pts[i] : Vec3f(-big));
        }
        part[t] = {mn, mx};
    });
    for (const auto& b : part) part[0] = {part[0][0].cwiseMin(b[0]), part[0][1].cwiseMax(b[1])};
    if ((part[0][0].array() > part[0][1].array()).any())
        throw Error("voxel_grid: the cloud has no finite point");
    return part[0];
}

[[noreturn]] void too_small(double leaf_m, const std::string& why) {
    throw Error("voxel_grid: leaf_m = " + std::to_string(leaf_m) +
                " is too small for this cloud (" + why +
                "); PCL would return the input unchanged; use a larger leaf_m");
}

// PCL's set-up, including its overflow test in float: int64((max - min) * inv) + 1 per axis,
// product > INT32_MAX refused. Coordinates whose cell number leaves int32 are refused too (PCL's
// int casts would be undefined there).
Grid make_grid(const Cloud& in, double leaf_m, int threads) {
    const auto [mn, mx] = finite_bounds(in.points, threads);
    Grid g;
    g.inv = 1.0f / static_cast<float>(leaf_m);
    g.inside = mn;
    const float limit = 2147483648.0f;  // 2^31
    double count = 1.0;
    std::array<uint64_t, 3> div{};
    for (int d = 0; d < 3; ++d) {
        const float extent = (mx[d] - mn[d]) * g.inv, a = mn[d] * g.inv, b = mx[d] * g.inv;
        if (!(extent < limit && std::abs(a) < limit && std::abs(b) < limit))
            too_small(leaf_m, "cell numbers leave int32");
        count *= static_cast<double>(static_cast<int64_t>(extent) + 1);
        const auto lo = static_cast<int64_t>(std::floor(a));
        div[d] = static_cast<uint64_t>(static_cast<int64_t>(std::floor(b)) - lo + 1);
        g.min_b[d] = static_cast<float>(lo);
    }
    if (count > static_cast<double>(std::numeric_limits<int32_t>::max()))
        too_small(leaf_m, std::to_string(static_cast<int64_t>(count)) + " voxels > INT32_MAX");
    g.mul1 = div[0], g.mul2 = div[0] * div[1], g.cells = div[0] * div[1] * div[2];
    return g;
}

// PCL: int(floor(v * inv) - float(min_b)). floor(s) by truncation, one down for negative
// fractions (exact for |s| < 2^31, which make_grid checked), without a libm call or a branch.
inline uint64_t axis_cell(float v, float inv, float min_b) {
    const float s = v * inv;
    const auto t = static_cast<int32_t>(s);
    const auto f = static_cast<float>(t - static_cast<int32_t>(static_cast<float>(t) > s));
    return static_cast<uint32_t>(static_cast<int32_t>(f - min_b));
}

// Voxel index (x fastest), PCL's order; kNone for a non-finite point.
inline uint64_t cell_key(const Vec3f& p, const Grid& g) {
    const bool ok = finite(p);
    const Vec3f q = ok ? p : g.inside;
    const uint64_t k = axis_cell(q.x(), g.inv, g.min_b.x()) +
                       axis_cell(q.y(), g.inv, g.min_b.y()) * g.mul1 +
                       axis_cell(q.z(), g.inv, g.min_b.z()) * g.mul2;
    return ok ? k : kNone;
}

inline uint32_t popcount(uint64_t w) { return static_cast<uint32_t>(__builtin_popcountll(w)); }

// Dense grid: an occupancy bitmap (one bit per cell, small enough to stay in cache) and the
// number of occupied cells before each word; a point's slot is the rank of its cell, so slots
// come in voxel-index order without a sort. Replaces each key by its slot; returns the count.
size_t slots_dense(const Cloud& in, const Grid& g, std::vector<uint64_t>& key, int threads) {
    const size_t words = static_cast<size_t>((g.cells + 63) / 64);
    std::vector<std::vector<uint64_t>> bits(static_cast<size_t>(std::max(1, threads)),
                                            std::vector<uint64_t>(words, 0));
    parallel_ranges(in.size(), threads, [&](size_t lo, size_t hi, size_t t) {
        uint64_t* b = bits[t].data();
        for (size_t i = lo; i < hi; ++i) {
            const uint64_t k = key[i] = cell_key(in.points[i], g);
            if (k != kNone) b[k >> 6] |= uint64_t{1} << (k & 63);
        }
    });
    std::vector<uint32_t> rank(words);
    uint32_t m = 0;
    for (size_t w = 0; w < words; ++w) {
        for (size_t t = 1; t < bits.size(); ++t) bits[0][w] |= bits[t][w];
        rank[w] = m, m += popcount(bits[0][w]);
    }
    const uint64_t* b = bits[0].data();
    parallel_ranges(in.size(), threads, [&](size_t lo, size_t hi, size_t) {
        for (size_t i = lo; i < hi; ++i) {
            const uint64_t k = key[i];
            if (k == kNone) continue;
            key[i] = rank[k >> 6] + popcount(b[k >> 6] & ((uint64_t{1} << (k & 63)) - 1));
        }
    });
    return m;
}

// Sparse grid: LSD radix sort of (key, point) pairs on the key's used bits, then one slot per
// run of equal keys. Replaces each key by its slot; returns the count.
size_t slots_sorted(const Cloud& in, const Grid& g, std::vector<uint64_t>& key, int threads) {
    parallel_ranges(in.size(), threads, [&](size_t lo, size_t hi, size_t) {
        for (size_t i = lo; i < hi; ++i) key[i] = cell_key(in.points[i], g);
    });
    using Pair = std::pair<uint64_t, uint32_t>;
    std::vector<Pair> a, b;
    a.reserve(key.size());
    for (size_t i = 0; i < key.size(); ++i)
        if (key[i] != kNone) a.emplace_back(key[i], static_cast<uint32_t>(i));
    b.resize(a.size());
    int bits = 0;
    while (bits < 64 && (g.cells - 1) >> bits) ++bits;
    constexpr int kDigit = 11;
    constexpr uint64_t kMask = (uint64_t{1} << kDigit) - 1;
    for (int shift = 0; shift < bits; shift += kDigit) {
        std::vector<size_t> start(kMask + 2, 0);
        for (const Pair& p : a) ++start[((p.first >> shift) & kMask) + 1];
        for (size_t d = 1; d < start.size(); ++d) start[d] += start[d - 1];
        for (const Pair& p : a) b[start[(p.first >> shift) & kMask]++] = p;
        a.swap(b);
    }
    size_t m = 0;
    for (size_t r = 0; r < a.size(); ++m)
        for (const uint64_t k = a[r].first; r < a.size() && a[r].first == k; ++r)
            key[a[r].second] = m;
    return m;
}

// Per-voxel sums, one cache line per voxel (the accumulation is a random walk over voxels):
// positions only, or with normals and colours. Intensity, when present, is summed beside.
struct alignas(32) SumXyz {
    Vec3d pos = Vec3d::Zero();
    uint32_t count = 0;
};
struct alignas(64) SumAll {
    Vec3d pos = Vec3d::Zero(), nrm = Vec3d::Zero();
    std::array<uint32_t, 3> rgb{};
    uint32_t count = 0;
};

template <class Sum>
struct Sums {
    std::vector<Sum> sum;
    std::vector<double> inten;
};

template <class Sum>
inline void add(Sum& a, const Cloud& in, size_t i) {
    a.pos += in.points[i].cast<double>();
    ++a.count;
    if constexpr (std::is_same_v<Sum, SumAll>) {
        if (in.has_normals()) a.nrm += in.normals[i].cast<double>();
        if (in.has_colors()) {
            const Rgb8 c = in.colors[i];
            a.rgb[0] += c.r, a.rgb[1] += c.g, a.rgb[2] += c.b;
        }
    }
}

// Every thread owns a contiguous range of slots and scans all points in input order, so each
// voxel is summed in the same order whatever the thread count.
template <class Sum>
Sums<Sum> accumulate(const Cloud& in, const std::vector<uint64_t>& slot, size_t m, int threads) {
    Sums<Sum> a{std::vector<Sum>(m), std::vector<double>(in.has_intensity() ? m : 0, 0.0)};
    parallel_ranges(m, threads, [&](size_t lo, size_t hi, size_t) {
        for (size_t i = 0; i < slot.size(); ++i) {
            const uint64_t s = slot[i];
            if (s - lo >= hi - lo) continue;  // non-finite (kNone) or another thread's
            add(a.sum[s], in, i);
            if (!a.inten.empty()) a.inten[s] += in.intensity[i];
        }
    });
    return a;
}

// Centroid fields beyond the position, as PCL's accumulators compute them.
inline void finish(const SumXyz&, Cloud&, size_t) {}
inline void finish(const SumAll& a, Cloud& out, size_t o) {
    if (!out.normals.empty())  // AccumulatorNormal renormalises; a zero sum stays zero
        out.normals[o] = (a.nrm.squaredNorm() > 0 ? a.nrm.normalized() : a.nrm).cast<float>();
    auto channel = [&](int c) {  // AccumulatorRGBA: float mean, truncated
        return static_cast<uint8_t>(static_cast<float>(a.rgb[c]) / static_cast<float>(a.count));
    };
    if (!out.colors.empty()) out.colors[o] = Rgb8{channel(0), channel(1), channel(2)};
}

// One output point per voxel with at least `need` points, in slot (= voxel-index) order.
template <class Sum>
Cloud centroids(const Cloud& in, const Sums<Sum>& a, uint32_t need, int threads) {
    std::vector<uint32_t> dst(a.sum.size());
    uint32_t n_out = 0;
    for (size_t s = 0; s < dst.size(); ++s) dst[s] = a.sum[s].count >= need ? n_out++ : UINT32_MAX;
    Cloud out;
    out.points.resize(n_out);
    if (in.has_normals()) out.normals.resize(n_out);
    if (in.has_colors()) out.colors.resize(n_out);
    if (in.has_intensity()) out.intensity.resize(n_out);
    parallel_ranges(dst.size(), threads, [&](size_t lo, size_t hi, size_t) {
        for (size_t s = lo; s < hi; ++s) {
            const uint32_t o = dst[s];
            if (o == UINT32_MAX) continue;
            const double n = a.sum[s].count;
            out.points[o] = (a.sum[s].pos / n).template cast<float>();
            finish(a.sum[s], out, o);
            if (!a.inten.empty()) out.intensity[o] = static_cast<float>(a.inten[s] / n);
        }
    });
    return out;
}

struct VoxelGrid final : CloudStage {
    double leaf_m;
    int64_t min_points;
    explicit VoxelGrid(const Params& p)
        : leaf_m(p.real("leaf_m")), min_points(p.integer("min_points")) {
        if (static_cast<float>(leaf_m) <= 0.f)  // > 0 as a double (schema), 0 as a float
            throw Error("voxel_grid: leaf_m must be a positive float, got " +
                        std::to_string(leaf_m));
    }

    Cloud apply(const Cloud& input, Context& ctx) const override {
        if (input.empty()) throw Error("voxel_grid: empty input cloud");
        if (input.size() > std::numeric_limits<uint32_t>::max())
            throw Error("voxel_grid: more than 2^32 - 1 points");
        // Below ~64k points per thread the threads cost more than they save.
        const int threads = static_cast<int>(std::clamp<size_t>(
            input.size() >> 16, 1, static_cast<size_t>(std::max(1, ctx.threads))));
        const Grid g = make_grid(input, leaf_m, threads);
        std::vector<uint64_t> slot(input.size());
        // The bitmap costs 1/8 byte per cell: use it while that is at most ~8 bytes per point.
        const bool dense =
            g.cells <= 64 * static_cast<uint64_t>(input.size()) + (uint64_t{1} << 24);
        const size_t m =
            dense ? slots_dense(input, g, slot, threads) : slots_sorted(input, g, slot, threads);
        const auto need = static_cast<uint32_t>(std::clamp<int64_t>(min_points, 1, UINT32_MAX));
        if (input.has_normals() || input.has_colors())
            return centroids(input, accumulate<SumAll>(input, slot, m, threads), need, threads);
        return centroids(input, accumulate<SumXyz>(input, slot, m, threads), need, threads);
    }
};

PCB_REGISTER_FILTER("voxel_grid", VoxelGrid, 1,
                    "voxel grid with PCL VoxelGrid's cells and centroids (fast, threads-invariant)",
                    param("leaf_m", 0.01, positive(), "voxel edge length", "m"),
                    param("min_points", 0, at_least(0),
                          "voxels with fewer points are dropped (0 and 1 keep all)", "points"));

}  // namespace
}  // namespace pcb
