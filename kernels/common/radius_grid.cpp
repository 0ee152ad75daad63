#include "kernels/common/radius_grid.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/error.hpp"

namespace pcb {

RadiusGrid make_radius_grid(const std::vector<Vec3f>& points, double r, size_t pad,
                            float pad_value) {
    if (!(r > 0) || !std::isfinite(r)) throw Error("radius grid: the radius must be positive");
    if (points.size() >= std::numeric_limits<uint32_t>::max())
        throw Error("radius grid: more than 4e9 points");
    RadiusGrid g;
    g.r = r;
    g.r2 = static_cast<float>(r * r);
    std::vector<uint32_t> finite;
    finite.reserve(points.size());
    for (size_t i = 0; i < points.size(); ++i)
        if (points[i].allFinite()) finite.push_back(static_cast<uint32_t>(i));
    const size_t n = finite.size();
    if (n == 0) {
        g.start.assign(1, 0);
        for (auto* v : {&g.x, &g.y, &g.z}) v->assign(pad, pad_value);
        return g;
    }
    double lo[3], hi[3];
    for (int a = 0; a < 3; ++a) lo[a] = hi[a] = points[finite[0]][a];
    for (const uint32_t i : finite)
        for (int a = 0; a < 3; ++a)
            lo[a] = std::min(lo[a], double(points[i][a])),
            hi[a] = std::max(hi[a], double(points[i][a]));
    // Cell r/2 (a 5^3 stencil, pruned by box distance) unless the grid would exceed 8 cells per
    // point (and 2^20): then coarser cells, searched further.
    // (And below 2^32 cells: cell ids are 32-bit; binding only above ~5e8 points.)
    const double limit = std::min(std::max(double(1 << 20), 8.0 * double(n)), 4294967000.0);
    double h = r / 2;
    auto cells = [&](double hh) {
        double c = 1;
        for (int a = 0; a < 3; ++a) c *= std::floor((hi[a] - lo[a]) / hh) + 1;
        return c;
    };
    while (cells(h) > limit) h *= 1.5;
    g.h = h;
    g.reach = std::max(1, static_cast<int>(std::ceil(r / h - 1e-12)));
    for (int a = 0; a < 3; ++a) {
        g.min[a] = lo[a];
        g.dims[a] = static_cast<int64_t>(std::floor((hi[a] - lo[a]) / h)) + 1;
    }
    const size_t ncell = static_cast<size_t>(g.dims[0] * g.dims[1] * g.dims[2]);
    std::vector<uint32_t> cell(n);
    for (size_t k = 0; k < n; ++k) {
        const Vec3f& p = points[finite[k]];
        int64_t c[3];
        for (int a = 0; a < 3; ++a) {
            c[a] = static_cast<int64_t>(std::floor((double(p[a]) - lo[a]) / h));
            c[a] = std::min(std::max<int64_t>(c[a], 0), g.dims[a] - 1);
        }
        cell[k] = static_cast<uint32_t>((c[0] * g.dims[1] + c[1]) * g.dims[2] + c[2]);
    }
    // Counting sort by cell (stable: points of a cell keep their input order).
    g.start.assign(ncell + 1, 0);
    for (const uint32_t c : cell) ++g.start[c + 1];
    for (size_t c = 0; c < ncell; ++c) g.start[c + 1] += g.start[c];
    std::vector<uint32_t> next(g.start.begin(), g.start.end() - 1);
    g.original.resize(n);
    for (size_t k = 0; k < n; ++k) g.original[next[cell[k]]++] = finite[k];
    for (auto* v : {&g.x, &g.y, &g.z}) v->assign(n + pad, pad_value);
    for (size_t s = 0; s < n; ++s) {
        const Vec3f& p = points[g.original[s]];
        g.x[s] = p.x(), g.y[s] = p.y(), g.z[s] = p.z();
    }
    return g;
}

}  // namespace pcb
