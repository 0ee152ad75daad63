// Small pieces several filters share (PCL-free).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "core/types.hpp"

namespace pcb {

/// Bounding box of the finite points; false (lo, hi untouched) when no point is finite.
inline bool finite_bounds(const std::vector<Vec3f>& points, Vec3f& lo, Vec3f& hi) {
    const float big = std::numeric_limits<float>::max();
    Vec3f mn = Vec3f::Constant(big), mx = Vec3f::Constant(-big);
    for (const auto& p : points)
        if (p.allFinite()) mn = mn.cwiseMin(p), mx = mx.cwiseMax(p);
    if ((mn.array() > mx.array()).any()) return false;
    lo = mn, hi = mx;
    return true;
}

/// The size a subsampler keeps from n points: `points` when > 0, else round(ratio * n); at
/// most n (asking for more keeps all).
inline size_t count_to_keep(int64_t points, double ratio, size_t n) {
    const size_t keep = points > 0
                            ? static_cast<size_t>(points)
                            : static_cast<size_t>(std::llround(ratio * static_cast<double>(n)));
    return std::min(keep, n);
}

}  // namespace pcb
