// Small pieces several filters share (PCL-free).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "core/error.hpp"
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

/// The body of the normal-estimation stages (normals, normals_pcl): the finite points of `input`
/// with the normals estimate(finite cloud) gives, replacing normals the cloud carries; a point
/// whose normal is undefined is removed when `drop` (counted "dropped" with the non-finite
/// points) or kept with its NaN normal. Errors name `method`.
template <class Estimate>
Cloud normals_stage(const std::string& method, const Cloud& input, bool drop,
                    std::map<std::string, double>& counts, const Estimate& estimate) {
    if (input.empty()) throw Error(method + ": empty input cloud");
    const Cloud finite = finite_points(input);
    if (finite.empty()) throw Error(method + ": no finite input point");
    const std::vector<Vec3f> normals = estimate(finite);
    Cloud out = finite.empty_like(finite.size());
    out.normals.reserve(finite.size());
    for (size_t i = 0; i < finite.size(); ++i) {
        if (drop && !normals[i].allFinite()) continue;
        out.push_from(finite, i);
        if (finite.has_normals())
            out.normals.back() = normals[i];
        else
            out.normals.push_back(normals[i]);
    }
    counts["dropped"] = static_cast<double>(input.size() - out.size());
    if (out.empty())
        throw Error(method + ": no point has 3 neighbours within radius_m; use a larger radius_m");
    return out;
}

}  // namespace pcb
