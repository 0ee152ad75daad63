// The uniform grid of the radius-search kernels (kernels/fpfh, kernels/normals): cells of r/2
// (coarser when the grid would exceed 8 cells per point), the finite points sorted by cell with a
// stable counting sort (the points of a cell keep their input order), coordinates as structure
// of arrays, so that a z run of cells is one contiguous range of points. for_ranges hands out the
// candidate ranges of a query (a superset of its neighbours within r); no neighbour list is
// built or sorted. PCL-free.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "core/types.hpp"

namespace pcb {

struct RadiusGrid {
    std::vector<float> x, y, z;      // sorted points, then `pad` padding points (see make)
    std::vector<uint32_t> original;  // input index of each sorted point
    std::vector<uint32_t> start;     // first sorted point of each cell; size cells + 1
    double r = 0.0, h = 0.0;         // radius and cell size
    float r2 = 0.0f;                 // float(r * r): FLANN's (PCL's) radius test is d2 < r2
    double min[3] = {0, 0, 0};
    int64_t dims[3] = {0, 0, 0};
    int reach = 1;  // cells searched on each side of the query's cell
    size_t size() const { return original.size(); }

    /// Calls fn(lo, hi) for every contiguous range of sorted points that may lie within r of q
    /// (a superset of the neighbours; each point in at most one range).
    template <class F>
    void for_ranges(float qx, float qy, float qz, const F& fn) const;
};

/// The grid over the finite points of `points` (non-finite ones are left out); x, y, z get `pad`
/// more entries of value `pad_value` after the sorted points (for loops that read past a range).
/// Throws pcb::Error for a radius that is not positive and finite, or 2^32 points or more.
RadiusGrid make_radius_grid(const std::vector<Vec3f>& points, double r, size_t pad = 0,
                            float pad_value = 0.0f);

template <class F>
void RadiusGrid::for_ranges(float qx, float qy, float qz, const F& fn) const {
    if (original.empty()) return;
    const double q[3] = {qx, qy, qz};
    // Pruning by the distance to a cell's box, widened so that no point passing the float test
    // is lost to rounding (the box is where the point's cell index says, up to float error).
    const double rr = r * (1.0 + 1e-5) + 1e-6;
    int64_t c[3];
    for (int a = 0; a < 3; ++a) {
        const double t = (q[a] - min[a]) / h;
        c[a] = static_cast<int64_t>(std::floor(std::min(1e12, std::max(-1e12, t))));
    }
    auto gap = [&](int a, int64_t i) {  // distance along axis a from q to cell slab i
        const double lo = min[a] + static_cast<double>(i) * h, hi = lo + h;
        return q[a] < lo ? lo - q[a] : q[a] > hi ? q[a] - hi : 0.0;
    };
    const int64_t x0 = std::max<int64_t>(0, c[0] - reach), x1 = std::min(dims[0] - 1, c[0] + reach);
    const int64_t y0 = std::max<int64_t>(0, c[1] - reach), y1 = std::min(dims[1] - 1, c[1] + reach);
    for (int64_t ix = x0; ix <= x1; ++ix) {
        const double gx = gap(0, ix);
        if (gx > rr) continue;
        for (int64_t iy = y0; iy <= y1; ++iy) {
            const double gy = gap(1, iy), rest = rr * rr - gx * gx - gy * gy;
            if (rest < 0) continue;
            const double zr = std::sqrt(rest);
            // Both clamped on both sides, so that a far query (|z| ~ 1e30) casts in range.
            const double zlo = std::clamp(std::floor((q[2] - zr - min[2]) / h), -1.0, 1e15),
                         zhi = std::clamp(std::floor((q[2] + zr - min[2]) / h), -1.0, 1e15);
            const int64_t z0 = std::max({int64_t{0}, c[2] - reach, static_cast<int64_t>(zlo)});
            const int64_t z1 = std::min({dims[2] - 1, c[2] + reach, static_cast<int64_t>(zhi)});
            if (z0 > z1) continue;
            const int64_t base = (ix * dims[1] + iy) * dims[2];
            const uint32_t lo = start[static_cast<size_t>(base + z0)],
                           hi = start[static_cast<size_t>(base + z1 + 1)];
            if (lo < hi) fn(lo, hi);
        }
    }
}

}  // namespace pcb
