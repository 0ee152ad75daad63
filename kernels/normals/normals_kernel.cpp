// The normals kernel (see normals_kernel.hpp for the definition it follows).
#include "kernels/normals/normals_kernel.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <limits>

#include "core/error.hpp"
#include "core/parallel.hpp"
#include "kernels/common/radius_grid.hpp"

namespace pcb::normals {
namespace {

constexpr int kLanes = 8;          // interleaved partial sums of the candidate loop
constexpr float kFar = 1e18f;      // padding coordinate: never within r, squares stay finite
constexpr uint32_t kChunk = 1024;  // sorted queries handed out at a time

using Grid = RadiusGrid;

/// The shared grid over the finite points, padded with kLanes far points so that the lane loop
/// may read past a range.
Grid make_grid(const std::vector<Vec3f>& points, double r) {
    return make_radius_grid(points, r, kLanes, kFar);
}

// PCL's computeRoots2 (pcl/common/impl/eigen.hpp), verbatim: note the double 4.0.
void roots2(float b, float c, float roots[3]) {
    roots[0] = 0.0f;
    float d = static_cast<float>(b * b - 4.0 * c);
    if (d < 0.0) d = 0.0;
    const float sd = std::sqrt(d);
    roots[2] = 0.5f * (b + sd);
    roots[1] = 0.5f * (b - sd);
}

// PCL's computeRoots, verbatim (m row-major, symmetric).
void roots3(const float* m, float roots[3]) {
    auto M = [&](int i, int j) { return m[3 * i + j]; };
    const float c0 = M(0, 0) * M(1, 1) * M(2, 2) + 2.0f * M(0, 1) * M(0, 2) * M(1, 2) -
                     M(0, 0) * M(1, 2) * M(1, 2) - M(1, 1) * M(0, 2) * M(0, 2) -
                     M(2, 2) * M(0, 1) * M(0, 1);
    const float c1 = M(0, 0) * M(1, 1) - M(0, 1) * M(0, 1) + M(0, 0) * M(2, 2) - M(0, 2) * M(0, 2) +
                     M(1, 1) * M(2, 2) - M(1, 2) * M(1, 2);
    const float c2 = M(0, 0) + M(1, 1) + M(2, 2);
    if (std::abs(c0) < std::numeric_limits<float>::epsilon()) return roots2(c2, c1, roots);
    const float s_inv3 = static_cast<float>(1.0 / 3.0);
    const float s_sqrt3 = std::sqrt(3.0f);
    const float c2_over_3 = c2 * s_inv3;
    float a_over_3 = (c1 - c2 * c2_over_3) * s_inv3;
    if (a_over_3 > 0.0f) a_over_3 = 0.0f;
    const float half_b = 0.5f * (c0 + c2_over_3 * (2.0f * c2_over_3 * c2_over_3 - c1));
    float q = half_b * half_b + a_over_3 * a_over_3 * a_over_3;
    if (q > 0.0f) q = 0.0f;
    const float rho = std::sqrt(-a_over_3);
    const float theta = std::atan2(std::sqrt(-q), half_b) * s_inv3;
    const float cos_theta = std::cos(theta);
    const float sin_theta = std::sin(theta);
    roots[0] = c2_over_3 + 2.0f * rho * cos_theta;
    roots[1] = c2_over_3 - rho * (cos_theta + s_sqrt3 * sin_theta);
    roots[2] = c2_over_3 - rho * (cos_theta - s_sqrt3 * sin_theta);
    if (roots[0] >= roots[1]) std::swap(roots[0], roots[1]);
    if (roots[1] >= roots[2]) {
        std::swap(roots[1], roots[2]);
        if (roots[0] >= roots[1]) std::swap(roots[0], roots[1]);
    }
    if (roots[0] <= 0) roots2(c2, c1, roots);
}

// One block of kLanes candidates (the first `valid` of them in the range): lane j sums candidate
// j's terms when its float squared distance (x, y, z summed in that order) is < r2. Selects and
// products by 1 or 0 change no value; the block is vectorised (16-byte vectors: 2 per lane row).
inline void lanes(const float* __restrict x, const float* __restrict y, const float* __restrict z,
                  float qx, float qy, float qz, float r2, uint32_t valid,
                  float (&__restrict acc)[10][kLanes]) {
    for (int j = 0; j < kLanes; ++j) {
        const float dx = x[j] - qx, dy = y[j] - qy, dz = z[j] - qz;
        const float d2 = dx * dx + dy * dy + dz * dz;
        const float w = (d2 < r2) & (uint32_t(j) < valid) ? 1.0f : 0.0f;
        acc[0][j] += w * (dx * dx);
        acc[1][j] += w * (dx * dy);
        acc[2][j] += w * (dx * dz);
        acc[3][j] += w * (dy * dy);
        acc[4][j] += w * (dy * dz);
        acc[5][j] += w * (dz * dz);
        acc[6][j] += w * dx;
        acc[7][j] += w * dy;
        acc[8][j] += w * dz;
        acc[9][j] += w;
    }
}

}  // namespace

void solve_plane(const float cov[9], float n[3], float& curvature) {
    // eigen33 (pcl/common/impl/eigen.hpp): scale, roots, the largest row cross product of
    // C - lambda0 I over its length (Eigen: cross as (a1 b2 - a2 b1, ...), squared norm summed as
    // x^2 + (y^2 + z^2), the first largest).
    float scale = 0.0f;
    for (int k = 0; k < 9; ++k) scale = std::max(scale, std::abs(cov[k]));
    if (scale <= std::numeric_limits<float>::min()) scale = 1.0f;
    float s[9];
    for (int k = 0; k < 9; ++k) s[k] = cov[k] / scale;
    float roots[3];
    roots3(s, roots);
    const float eigenvalue = roots[0] * scale;
    for (int k = 0; k < 3; ++k) s[4 * k] -= roots[0];
    float cr[3][3];
    auto cross = [&](const float* a, const float* b, float* out) {
        out[0] = a[1] * b[2] - a[2] * b[1];
        out[1] = a[2] * b[0] - a[0] * b[2];
        out[2] = a[0] * b[1] - a[1] * b[0];
    };
    cross(s, s + 3, cr[0]);
    cross(s, s + 6, cr[1]);
    cross(s + 3, s + 6, cr[2]);
    int best = 0;
    float length = 0.0f;
    for (int k = 0; k < 3; ++k) {
        const float len =
            std::sqrt(cr[k][0] * cr[k][0] + (cr[k][1] * cr[k][1] + cr[k][2] * cr[k][2]));
        if (k == 0 || len > length) length = len, best = k;
    }
    for (int a = 0; a < 3; ++a) n[a] = cr[best][a] / length;
    const float eig_sum = cov[0] + cov[4] + cov[8];
    curvature = eig_sum != 0 ? std::abs(eigenvalue / eig_sum) : 0.0f;
}

Result estimate(const std::vector<Vec3f>& points, double radius_m, const Vec3f& viewpoint,
                int threads) {
    if (!(radius_m > 0) || !std::isfinite(radius_m))
        throw Error("normals: the radius must be positive");
    if (points.size() >= std::numeric_limits<uint32_t>::max())
        throw Error("normals: more than 4e9 points");
    const float nan = std::numeric_limits<float>::quiet_NaN();
    Result out;
    out.normals.assign(points.size(), Vec3f(nan, nan, nan));
    out.curvature.assign(points.size(), nan);
    const Grid g = make_grid(points, radius_m);
    const float r2 = static_cast<float>(radius_m * radius_m);
    const float vx = viewpoint.x(), vy = viewpoint.y(), vz = viewpoint.z();
    const float* X = g.x.data();
    const float* Y = g.y.data();
    const float* Z = g.z.data();

    // One sorted point: PCL's computeMeanAndCovarianceMatrix with K = the point, sums in lanes.
    auto one = [&](uint32_t s) {
        const float qx = X[s], qy = Y[s], qz = Z[s];
        float acc[10][kLanes] = {};  // xx xy xz yy yz zz x y z count
        g.for_ranges(qx, qy, qz, [&](uint32_t lo, uint32_t hi) {
            for (uint32_t b = lo; b < hi; b += kLanes)
                lanes(X + b, Y + b, Z + b, qx, qy, qz, r2, hi - b, acc);
        });
        float a[10];
        for (int k = 0; k < 10; ++k) {
            a[k] = acc[k][0];
            for (int j = 1; j < kLanes; ++j) a[k] += acc[k][j];
        }
        if (a[9] < 3.0f) return;  // PCL: fewer than 3 neighbours, NaN normal and curvature
        for (int k = 0; k < 9; ++k) a[k] /= a[9];
        float cov[9];
        cov[0] = a[0] - a[6] * a[6];
        cov[1] = a[1] - a[6] * a[7];
        cov[2] = a[2] - a[6] * a[8];
        cov[4] = a[3] - a[7] * a[7];
        cov[5] = a[4] - a[7] * a[8];
        cov[8] = a[5] - a[8] * a[8];
        cov[3] = cov[1], cov[6] = cov[2], cov[7] = cov[5];
        float n[3], curvature;
        solve_plane(cov, n, curvature);
        // flipNormalTowardsViewpoint (float version).
        const float cos_theta = (vx - qx) * n[0] + (vy - qy) * n[1] + (vz - qz) * n[2];
        if (cos_theta < 0) n[0] *= -1, n[1] *= -1, n[2] *= -1;
        const uint32_t i = g.original[s];
        out.normals[i] = Vec3f(n[0], n[1], n[2]);
        out.curvature[i] = curvature;
    };

    const size_t n = g.size();
    std::atomic<size_t> next{0};
    parallel_ranges(size_t(threads_for(n, threads, kChunk)), threads_for(n, threads, kChunk),
                    [&](size_t, size_t, size_t) {
                        for (;;) {
                            const size_t lo = next.fetch_add(kChunk);
                            if (lo >= n) return;
                            const size_t hi = std::min(n, lo + kChunk);
                            for (size_t s = lo; s < hi; ++s) one(static_cast<uint32_t>(s));
                        }
                    });
    return out;
}

}  // namespace pcb::normals
