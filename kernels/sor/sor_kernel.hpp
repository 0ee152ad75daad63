// Statistical outlier removal kernel shared by `sor` and `fcsor`: the mean distance from each
// point to its k nearest other points, computed exactly as PCL 1.13's StatisticalOutlierRemoval
// computes it (pcl/filters/impl/statistical_outlier_removal.hpp, checked against the compiled
// libpcl_filters 1.13: sqrtsd of the float squared distance, double sums), and PCL's cut on it.
// PCL-free: an exact kNN on a uniform grid (a nanoflann k-d tree for the points the grid cannot
// certify) instead of FLANN's k-d tree. Ties at equal distance do not change d, so an exact kNN
// gives PCL's d whatever order ties come in.
// @note Bit equality assumes neither PCL nor this code fuses a*b + c into an FMA (true of the
// baseline x86-64 builds here; -march=native with FMA contraction could move the last bit).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "core/error.hpp"
#include "core/types.hpp"

namespace pcb::sor {

/// Points whose three coordinates are finite (PCL indexes only these).
inline size_t count_finite(const std::vector<Vec3f>& points) {
    return static_cast<size_t>(
        std::count_if(points.begin(), points.end(), [](const Vec3f& p) { return p.allFinite(); }));
}

/// d_i of PCL's first pass, bit for bit: the k + 1 nearest squared distances of point i among
/// all finite points (float, ((dx*dx + dy*dy) + dz*dz) as FLANN's L2_Simple), sorted ascending;
/// the first (0, the point itself or a duplicate) dropped; the sum of sqrt(double(sq)) over the
/// other k in that order, divided by k in double, stored as float. Points with a non-finite
/// coordinate get 0, as in PCL. `only` (one flag per point, optional): d only for flagged
/// points (neighbours are still searched among all points); the others get 0.
/// Requires 1 <= k < count_finite(points). Parallel over `threads`; the result does not
/// depend on the thread count.
std::vector<float> mean_knn_distances(const std::vector<Vec3f>& points, int k, int threads,
                                      const std::vector<uint8_t>* only = nullptr);

/// PCL's threshold: with sum and sq_sum accumulated in double over every d in input order
/// (sq_sum adds the float product d*d), mean = sum/n, variance = (sq_sum - sum*sum/n)/(n-1),
/// threshold = mean + std_mul*sqrt(variance); n = `n_valid` (the finite points).
struct Cut {
    double mean = 0, stddev = 0, threshold = 0;
};
inline Cut pcl_cut(const std::vector<float>& d, size_t n_valid, double std_mul) {
    double sum = 0, sq_sum = 0;
    for (const float v : d) sum += v, sq_sum += v * v;  // v * v: a float product, as in PCL
    const auto n = static_cast<double>(n_valid);
    Cut cut;
    cut.mean = sum / n;
    cut.stddev = std::sqrt((sq_sum - sum * sum / n) / (n - 1));
    cut.threshold = cut.mean + std_mul * cut.stddev;
    return cut;
}

/// Throws pcb::Error naming `method` for an empty cloud, or k outside [1, finite points - 1].
inline void check_input(const std::string& method, const Cloud& input, int64_t k) {
    if (input.empty())
        throw Error(method + ": the input cloud is empty; give it a cloud with more than k = " +
                    std::to_string(k) + " points (check the stage before it)");
    const size_t finite = count_finite(input.points);
    if (k < 1 || static_cast<size_t>(k) >= finite)
        throw Error(method + ": k = " + std::to_string(k) + " needs at least k + 1 = " +
                    std::to_string(k + 1) + " points with finite coordinates, the input has " +
                    std::to_string(finite) + "; lower k or give it a denser cloud");
}

/// PCL removes a point when d > threshold; the rest (a NaN threshold included) are inliers.
inline bool pcl_inlier(float d, double threshold) { return !(static_cast<double>(d) > threshold); }

}  // namespace pcb::sor
