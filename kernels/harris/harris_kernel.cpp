// The Harris3D kernel (see harris_kernel.hpp for the definition it follows).
#include "kernels/harris/harris_kernel.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>

#include "core/error.hpp"
#include "core/parallel.hpp"

namespace pcb::harris {
namespace {

constexpr int kLanes = 8;          // interleaved partial sums of the candidate loop
constexpr float kFar = 1e18f;      // padding coordinate: never within r, squares stay finite
constexpr uint32_t kChunk = 1024;  // sorted points handed out at a time

// Calls one(s) for every sorted point s, `threads` threads taking chunks as they free up.
template <class F>
void for_sorted(size_t n, int threads, const F& one) {
    std::atomic<size_t> next{0};
    const int t = threads_for(n, threads, kChunk);
    parallel_ranges(size_t(t), t, [&](size_t, size_t, size_t) {
        for (;;) {
            const size_t lo = next.fetch_add(kChunk);
            if (lo >= n) return;
            const size_t hi = std::min(n, lo + kChunk);
            for (size_t s = lo; s < hi; ++s) one(static_cast<uint32_t>(s));
        }
    });
}

// One block of kLanes candidates (the first `valid` of them in the range): lane j adds candidate
// j's n n^T when its float squared distance is < r2 and its normal is finite (ok = 1). Products by
// 1 or 0 change no value (w is ok[j] or +0 exactly); written as a product, not a select, so the
// block vectorises with SSE as well as AVX2.
inline void lanes(const float* __restrict x, const float* __restrict y, const float* __restrict z,
                  const float* __restrict nx, const float* __restrict ny,
                  const float* __restrict nz, const float* __restrict ok, float qx, float qy,
                  float qz, float r2, uint32_t valid, float (&__restrict acc)[7][kLanes]) {
    for (int j = 0; j < kLanes; ++j) {
        const float dx = x[j] - qx, dy = y[j] - qy, dz = z[j] - qz;
        const float d2 = dx * dx + dy * dy + dz * dz;
        const float w = ok[j] * static_cast<float>((d2 < r2) & (uint32_t(j) < valid));
        const float a = nx[j], b = ny[j], c = nz[j];
        acc[0][j] += w * (a * a);
        acc[1][j] += w * (a * b);
        acc[2][j] += w * (a * c);
        acc[3][j] += w * (b * b);
        acc[4][j] += w * (b * c);
        acc[5][j] += w * (c * c);
        acc[6][j] += w;
    }
}

// The 7 sums (n n^T and the count) of sorted point s over its neighbours. Compiled twice, for
// AVX2 (one 8-lane block is one instruction) and for the baseline (two 4-lane halves); the loader
// picks one for this CPU. The lanes do the same IEEE operations either way (no FMA: -mavx2 does
// not enable it), so the sums are bit-identical on every machine.
struct SumInput {
    const RadiusGrid* grid;
    const float *nx, *ny, *nz, *ok;
};
__attribute__((target_clones("avx2", "default"))) void point_sums(const SumInput& in, uint32_t s,
                                                                  float (&a)[7]) {
    const RadiusGrid& g = *in.grid;
    const float* X = g.x.data();
    const float* Y = g.y.data();
    const float* Z = g.z.data();
    const float qx = X[s], qy = Y[s], qz = Z[s], r2 = g.r2;
    // The candidate ranges first (at most (2 reach + 1)^2 = 25 columns), so that the block loop
    // is compiled inside this function, for its target.
    float acc[7][kLanes] = {};
    uint32_t range[2 * 32];
    int ranges = 0;
    auto sum_ranges = [&] {
        for (int k = 0; k < ranges; ++k) {
            const uint32_t lo = range[2 * k], hi = range[2 * k + 1];
            for (uint32_t b = lo; b < hi; b += kLanes)
                lanes(X + b, Y + b, Z + b, in.nx + b, in.ny + b, in.nz + b, in.ok + b, qx, qy, qz,
                      r2, hi - b, acc);
        }
        ranges = 0;
    };
    g.for_ranges(qx, qy, qz, [&](uint32_t lo, uint32_t hi) {
        if (ranges == 32) sum_ranges();  // not reached: reach <= 2 (radius_grid.cpp)
        range[2 * ranges] = lo, range[2 * ranges + 1] = hi, ++ranges;
    });
    sum_ranges();
    for (int k = 0; k < 7; ++k) {
        a[k] = acc[k][0];
        for (int j = 1; j < kLanes; ++j) a[k] += acc[k][j];
    }
}

}  // namespace

Surface::Surface(const std::vector<Vec3f>& points, const std::vector<Vec3f>& normals,
                 double radius_m, int threads)
    : n_(points.size()) {
    if (normals.size() != points.size())
        throw Error("harris3d: " + std::to_string(normals.size()) + " normals for " +
                    std::to_string(points.size()) + " points");
    if (!(radius_m > 0) || !std::isfinite(radius_m))
        throw Error("harris3d: the radius must be positive");
    if (points.size() >= std::numeric_limits<uint32_t>::max())
        throw Error("harris3d: more than 4e9 points");
    grid_ = make_radius_grid(points, radius_m, kLanes, kFar);
    cov_.assign(6 * n_, 0.0f);
    const size_t m = grid_.size();
    // The normals in sorted order (0 with ok = 0 where not finite), padded like the coordinates.
    std::vector<float> nx(m + kLanes, 0.0f), ny(m + kLanes, 0.0f), nz(m + kLanes, 0.0f),
        ok(m + kLanes, 0.0f);
    for (size_t s = 0; s < m; ++s) {
        const Vec3f& v = normals[grid_.original[s]];
        if (!v.allFinite()) continue;
        nx[s] = v.x(), ny[s] = v.y(), nz[s] = v.z(), ok[s] = 1.0f;
    }
    const SumInput in{&grid_, nx.data(), ny.data(), nz.data(), ok.data()};
    for_sorted(m, threads, [&](uint32_t s) {
        float a[7];
        point_sums(in, s, a);
        if (a[6] == 0.0f) return;  // no neighbour with a normal: C = 0, as PCL's fill
        float* c = &cov_[6 * size_t(grid_.original[s])];
        for (int k = 0; k < 6; ++k) c[k] = a[k] / a[6];
    });
}

void Surface::covariance(size_t i, float c[6]) const { std::copy_n(&cov_[6 * i], 6, c); }

std::vector<float> Surface::response(Response which) const {
    std::vector<float> out(n_, 0.0f);
    for (size_t i = 0; i < n_; ++i) {
        const float* c = &cov_[6 * i];
        const float xx = c[0], xy = c[1], xz = c[2], yy = c[3], yz = c[4], zz = c[5];
        const float trace = xx + yy + zz;
        if (trace == 0) continue;  // also every non-finite point (C = 0)
        if (which == Response::tomasi) {
            Eigen::Matrix3d m;
            m << xx, xy, xz, xy, yy, yz, xz, yz, zz;
            Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es;
            es.computeDirect(m, Eigen::EigenvaluesOnly);
            out[i] = static_cast<float>(es.eigenvalues()(0));
            continue;
        }
        const float det =
            xx * yy * zz + 2.0f * xy * xz * yz - xz * xz * yy - xy * xy * zz - yz * yz * xx;
        switch (which) {
            case Response::harris:
                out[i] = 0.04f + det - 0.04f * trace * trace;
                break;
            case Response::noble:
                out[i] = det / trace;
                break;
            case Response::lowe:
                out[i] = det / (trace * trace);
                break;
            case Response::tomasi:
                break;
        }
    }
    return out;
}

std::vector<uint32_t> Surface::local_maxima(const std::vector<float>& response, float threshold,
                                            int threads) const {
    if (response.size() != n_)
        throw Error("harris3d: " + std::to_string(response.size()) + " responses for " +
                    std::to_string(n_) + " points");
    const size_t m = grid_.size();
    // Responses in sorted order, padded with -inf (never larger than anything).
    std::vector<float> rs(m + kLanes, -std::numeric_limits<float>::infinity());
    for (size_t s = 0; s < m; ++s) rs[s] = response[grid_.original[s]];
    std::vector<char> keep(n_, 0);
    const float r2 = grid_.r2;
    const float* X = grid_.x.data();
    const float* Y = grid_.y.data();
    const float* Z = grid_.z.data();
    for_sorted(m, threads, [&](uint32_t s) {
        const float mine = rs[s];
        if (!std::isfinite(mine) || mine < threshold) return;
        const float qx = X[s], qy = Y[s], qz = Z[s];
        bool is_max = true;
        grid_.for_ranges(qx, qy, qz, [&](uint32_t lo, uint32_t hi) {
            for (uint32_t b = lo; is_max && b < hi; b += kLanes) {
                int larger = 0;
                for (int j = 0; j < kLanes; ++j) {
                    const float dx = X[b + j] - qx, dy = Y[b + j] - qy, dz = Z[b + j] - qz;
                    const float d2 = dx * dx + dy * dy + dz * dz;
                    larger |= (d2 < r2) & (b + uint32_t(j) < hi) & (rs[b + j] > mine);
                }
                if (larger) is_max = false;
            }
        });
        if (is_max) keep[grid_.original[s]] = 1;
    });
    std::vector<uint32_t> out;
    for (size_t i = 0; i < n_; ++i)
        if (keep[i]) out.push_back(static_cast<uint32_t>(i));
    return out;
}

}  // namespace pcb::harris
