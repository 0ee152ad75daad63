// The naive twin of our FPFH kernel: PCL 1.13's FPFHEstimation retyped step by step from its
// source (features/src/pfh.cpp computePairFeatures with Eigen::Vector4f, fpfh.hpp
// computePointSPFHSignature and weightPointSPFHSignature, FLANN's L2_Simple strict radius test),
// with brute-force neighbour sets: every surface point is tested against every query. Float
// repeated additions of 100 / (n - 1) as PCL does. Only for small clouds (tests).
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <limits>
#include <vector>

#include "core/types.hpp"

namespace pcb::test {

inline bool pcl_pair_features(const Eigen::Vector4f& p1, const Eigen::Vector4f& n1,
                              const Eigen::Vector4f& p2, const Eigen::Vector4f& n2, float& f1,
                              float& f2, float& f3, float& f4) {
    Eigen::Vector4f dp2p1 = p2 - p1;
    dp2p1[3] = 0.0f;
    f4 = dp2p1.norm();
    if (f4 == 0.0f) {
        f1 = f2 = f3 = f4 = 0.0f;
        return false;
    }
    Eigen::Vector4f n1_copy = n1, n2_copy = n2;
    n1_copy[3] = n2_copy[3] = 0.0f;
    const float angle1 = n1_copy.dot(dp2p1) / f4;
    const float angle2 = n2_copy.dot(dp2p1) / f4;
    if (std::acos(std::fabs(angle1)) > std::acos(std::fabs(angle2))) {
        n1_copy = n2;
        n2_copy = n1;
        n1_copy[3] = n2_copy[3] = 0.0f;
        dp2p1 *= (-1);
        f3 = -angle2;
    } else {
        f3 = angle1;
    }
    Eigen::Vector4f v = dp2p1.cross3(n1_copy);
    const float v_norm = v.norm();
    if (v_norm == 0.0f) {
        f1 = f2 = f3 = f4 = 0.0f;
        return false;
    }
    v /= v_norm;
    Eigen::Vector4f w = n1_copy.cross3(v);
    v[3] = 0.0f;
    f2 = v.dot(n2_copy);
    w[3] = 0.0f;
    f1 = std::atan2(w.dot(n2_copy), n1_copy.dot(n2_copy));
    return true;
}

/// Brute-force neighbours of q (FLANN L2_Simple: sum of (q - p)^2 over x, y, z; strict < r^2).
inline void naive_neighbours(const std::vector<Vec3f>& pts, const Vec3f& q, double r,
                             std::vector<size_t>& idx, std::vector<float>& d2) {
    idx.clear(), d2.clear();
    const float r2 = static_cast<float>(r * r);
    for (size_t j = 0; j < pts.size(); ++j) {
        float s = 0;
        for (int a = 0; a < 3; ++a) {
            const float d = q[a] - pts[j][a];
            s += d * d;
        }
        if (s < r2) idx.push_back(j), d2.push_back(s);
    }
}

/// PCL's FPFH of each query over the surface (pts, unit normals), 33 values per row; NaN rows
/// for a query without neighbours.
inline std::vector<float> naive_fpfh(const std::vector<Vec3f>& pts, const std::vector<Vec3f>& nrm,
                                     const std::vector<Vec3f>& queries, double r) {
    const int nb = 11;
    const float d_pi = 1.0f / (2.0f * static_cast<float>(M_PI));
    std::vector<std::vector<float>> spfh(pts.size());
    std::vector<size_t> idx;
    std::vector<float> d2;
    auto vec4 = [](const Vec3f& v, float w) { return Eigen::Vector4f(v.x(), v.y(), v.z(), w); };
    auto spfh_of = [&](size_t p) -> const std::vector<float>& {
        auto& h = spfh[p];
        if (!h.empty()) return h;
        h.assign(33, 0.0f);
        std::vector<size_t> nn;
        std::vector<float> nd;
        naive_neighbours(pts, pts[p], r, nn, nd);
        const float incr = 100.0f / static_cast<float>(nn.size() - 1);
        for (const size_t q : nn) {
            if (q == p) continue;
            float f[4];
            if (!pcl_pair_features(vec4(pts[p], 1), vec4(nrm[p], 0), vec4(pts[q], 1),
                                   vec4(nrm[q], 0), f[0], f[1], f[2], f[3]))
                continue;
            int i = static_cast<int>(std::floor(nb * ((f[0] + M_PI) * d_pi)));
            h[static_cast<size_t>(std::min(std::max(i, 0), nb - 1))] += incr;
            i = static_cast<int>(std::floor(nb * ((f[1] + 1.0) * 0.5)));
            h[static_cast<size_t>(nb + std::min(std::max(i, 0), nb - 1))] += incr;
            i = static_cast<int>(std::floor(nb * ((f[2] + 1.0) * 0.5)));
            h[static_cast<size_t>(2 * nb + std::min(std::max(i, 0), nb - 1))] += incr;
        }
        return h;
    };
    std::vector<float> out(queries.size() * 33, std::numeric_limits<float>::quiet_NaN());
    for (size_t k = 0; k < queries.size(); ++k) {
        naive_neighbours(pts, queries[k], r, idx, d2);
        if (idx.empty()) continue;
        std::vector<float> hist(33, 0.0f);
        double sum[3] = {0, 0, 0};
        for (size_t m = 0; m < idx.size(); ++m) {
            if (d2[m] == 0) continue;
            const float weight = 1.0f / d2[m];
            const auto& h = spfh_of(idx[m]);
            for (int part = 0; part < 3; ++part)
                for (int b = 0; b < nb; ++b) {
                    const float v = h[static_cast<size_t>(part * nb + b)] * weight;
                    sum[part] += v;
                    hist[static_cast<size_t>(part * nb + b)] += v;
                }
        }
        for (int part = 0; part < 3; ++part) {
            const double f = sum[part] != 0 ? 100.0 / sum[part] : 0.0;
            for (int b = 0; b < nb; ++b)
                out[k * 33 + static_cast<size_t>(part * nb + b)] =
                    static_cast<float>(hist[static_cast<size_t>(part * nb + b)] * f);
        }
    }
    return out;
}

}  // namespace pcb::test
