// Seeded rigid RANSAC over matched pairs, the 3DFeat-Net / USIP protocol (docs/metrics.md).
#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>

#include "core/random.hpp"
#include "kernels/ransac/ransac.hpp"

namespace pcb::ransac {
namespace {

constexpr int kSampleSize = 3;

// Duplicate or (nearly) collinear triangle: |e1 x e2| <= 1e-6 |e1| |e2| (sine of the angle).
bool degenerate(const Vec3f& a, const Vec3f& b, const Vec3f& c) {
    const Vec3d e1 = (b - a).cast<double>(), e2 = (c - a).cast<double>();
    const double scale = e1.norm() * e2.norm();
    return !(scale > 0.0) || e1.cross(e2).norm() <= 1e-6 * scale;
}

Pose fit_sample(const std::vector<Vec3f>& src, const std::vector<Vec3f>& dst, const size_t* idx) {
    Eigen::Matrix3d s, d;
    for (int k = 0; k < kSampleSize; ++k) {
        s.col(k) = src[idx[k]].cast<double>();
        d.col(k) = dst[idx[k]].cast<double>();
    }
    Pose T;
    T.matrix() = Eigen::umeyama(s, d, false);
    return T;
}

std::vector<int64_t> inlier_indices(const std::vector<Vec3f>& src, const std::vector<Vec3f>& dst,
                                    const Pose& T, double threshold_m) {
    std::vector<int64_t> out;
    for (size_t i = 0; i < src.size(); ++i)
        if ((dst[i].cast<double>() - T * src[i].cast<double>()).norm() < threshold_m)
            out.push_back(static_cast<int64_t>(i));
    return out;
}

}  // namespace

int64_t required_trials(double w, double confidence) {
    const double w3 = w * w * w;
    if (!(w3 > 0.0)) return std::numeric_limits<int64_t>::max();
    if (w3 >= 1.0) return 0;
    const double n = std::ceil(std::log(1.0 - confidence) / std::log(1.0 - w3));  // docs/metrics.md
    if (!(n < 9.0e18)) return std::numeric_limits<int64_t>::max();
    return std::max<int64_t>(static_cast<int64_t>(n), 0);
}

int64_t count_inliers(const std::vector<Vec3f>& src, const std::vector<Vec3f>& dst,
                      const Pose& T_target_source, double threshold_m) {
    return static_cast<int64_t>(inlier_indices(src, dst, T_target_source, threshold_m).size());
}

Pose fit_rigid(const std::vector<Vec3f>& src, const std::vector<Vec3f>& dst,
               const std::vector<int64_t>& indices) {
    Eigen::Matrix3Xd s(3, indices.size()), d(3, indices.size());
    for (size_t k = 0; k < indices.size(); ++k) {
        s.col(static_cast<Eigen::Index>(k)) = src[static_cast<size_t>(indices[k])].cast<double>();
        d.col(static_cast<Eigen::Index>(k)) = dst[static_cast<size_t>(indices[k])].cast<double>();
    }
    Pose T;
    T.matrix() = Eigen::umeyama(s, d, false);
    return T;
}

Result ransac_rigid(const std::vector<Vec3f>& src, const std::vector<Vec3f>& dst,
                    const Options& options, uint64_t seed) {
    Result result;
    const size_t n = std::min(src.size(), dst.size());
    if (n < static_cast<size_t>(kSampleSize)) return result;
    std::mt19937_64 rng(seed);
    std::vector<size_t> order(n);
    std::iota(order.begin(), order.end(), size_t{0});
    int64_t needed = options.max_iterations;  // N of the adaptive rule, before any hypothesis
    int64_t best = -1;
    Pose best_T = Pose::Identity();
    while (result.iterations < options.max_iterations &&
           result.iterations < std::max(options.min_iterations, needed)) {
        ++result.iterations;
        for (size_t k = 0; k < kSampleSize; ++k)  // partial Fisher-Yates: 3 distinct pairs
            std::swap(order[k], order[k + uniform_index(rng, n - k)]);
        const size_t* idx = order.data();
        if (degenerate(src[idx[0]], src[idx[1]], src[idx[2]]) ||
            degenerate(dst[idx[0]], dst[idx[1]], dst[idx[2]]))
            continue;
        const Pose T = fit_sample(src, dst, idx);
        const int64_t inliers = count_inliers(src, dst, T, options.inlier_threshold_m);
        if (inliers < best) continue;
        best = inliers;
        best_T = T;
        needed = required_trials(static_cast<double>(inliers) / static_cast<double>(n),
                                 options.confidence);
    }
    if (best < kSampleSize) return result;
    result.hypothesis_inliers = best;
    const auto inliers = inlier_indices(src, dst, best_T, options.inlier_threshold_m);
    result.T_target_source = fit_rigid(src, dst, inliers);
    result.inliers = count_inliers(src, dst, result.T_target_source, options.inlier_threshold_m);
    result.converged = true;
    return result;
}

}  // namespace pcb::ransac
