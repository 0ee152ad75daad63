// iss_open3d: Open3D 0.16's geometry::keypoint::ComputeISSKeypoints, the peer of `iss`. Its
// scatter matrix differs from PCL's: utility::ComputeCovariance of the neighbours within
// salient_radius (about their mean, divided by their count), zero below min_neighbors; the
// ratio tests, the saliency l3 and the suppression (at least min_neighbors points within
// non_max_radius, none with a larger l3) are as in PCL. So keypoints lie near `iss`'s but need
// not coincide. Radii: when either is 0, Open3D replaces both by 6 and 4 times the model
// resolution (the mean distance from each point to its nearest other point).
//
// Open3D returns positions only (the selected input points, as doubles): each is mapped back to
// its input index by exact position (duplicated points: the lowest index). response = l3 of the
// same covariance Open3D thresholded, recomputed here with Open3D's KDTreeFlann and
// ComputeCovariance at each keypoint (m^2).
// Threads: Open3D 0.16.1's suppression loop appends to a shared vector from an OpenMP loop
// without a lock (a data race), so the call runs with one OpenMP thread whatever ctx.threads;
// the output is sorted by source index. Non-finite points are not given to Open3D.
#include <open3d/geometry/KDTreeFlann.h>
#include <open3d/geometry/Keypoint.h>
#include <open3d/geometry/PointCloud.h>
#include <open3d/utility/Eigen.h>

#include <Eigen/Eigenvalues>
#include <array>
#include <cmath>
#include <map>
#include <stdexcept>

#include "core/error.hpp"
#include "core/omp_scope.hpp"
#include "core/registry.hpp"
#include "methods/detectors/keypoint_util.hpp"

namespace pcb {
namespace {

// Open3D's ComputeModelResolution: mean distance to the nearest other point.
double model_resolution(const open3d::geometry::PointCloud& pc,
                        const open3d::geometry::KDTreeFlann& tree) {
    std::vector<int> nn(2);
    std::vector<double> sq(2);
    double sum = 0.0;
    for (const auto& p : pc.points_)
        if (tree.SearchKNN(p, 2, nn, sq) != 0) sum += std::sqrt(sq[1]);
    return sum / static_cast<double>(pc.points_.size());
}

// l3 of Open3D's covariance at p (0 when it has fewer than min_neighbors neighbours).
double saliency(const open3d::geometry::PointCloud& pc, const open3d::geometry::KDTreeFlann& tree,
                const Eigen::Vector3d& p, double radius, int min_neighbors) {
    std::vector<int> nn;
    std::vector<double> sq;
    if (tree.SearchRadius(p, radius, nn, sq) < min_neighbors) return 0.0;
    const Eigen::Matrix3d cov = open3d::utility::ComputeCovariance(pc.points_, nn);
    return Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov, Eigen::EigenvaluesOnly)
        .eigenvalues()[0];
}

struct IssOpen3d final : Detector, keypoints::IssParams {
    static constexpr bool kSeedFree = true;  // no use of Context::seed
    explicit IssOpen3d(const Params& p) : IssParams(p) {}

    Keypoints detect(const Cloud& input, Context&) const override {
        const keypoints::FinitePart part = keypoints::finite_part(input, "iss_open3d");
        open3d::geometry::PointCloud pc;
        pc.points_.reserve(part.cloud.size());
        std::map<std::array<float, 3>, int64_t> index_of;  // exact position -> lowest index
        for (size_t i = 0; i < part.cloud.size(); ++i) {
            const Vec3f& q = part.cloud.points[i];
            pc.points_.push_back(q.cast<double>());
            index_of.emplace(std::array<float, 3>{q.x(), q.y(), q.z()}, part.source[i]);
        }
        const open3d::geometry::KDTreeFlann tree(pc);
        double salient = salient_radius_m, non_max = non_max_radius_m;
        if (salient == 0.0 || non_max == 0.0) {
            const double resolution = model_resolution(pc, tree);
            salient = 6.0 * resolution, non_max = 4.0 * resolution;
        }
        std::shared_ptr<open3d::geometry::PointCloud> found;
        try {
            OmpThreadsScope one_thread(1);
            found = open3d::geometry::keypoint::ComputeISSKeypoints(
                pc, salient, non_max, gamma_21, gamma_32, static_cast<int>(min_neighbors));
        } catch (const std::runtime_error& e) {  // Open3D's LogError
            throw Error(std::string("iss_open3d: Open3D failed (") + e.what() + ")");
        }
        std::vector<int64_t> indices;
        std::vector<float> response;
        for (const auto& p : found->points_) {
            const Vec3f q = p.cast<float>();
            const auto it = index_of.find({q.x(), q.y(), q.z()});
            if (it == index_of.end()) throw Error("iss_open3d: a keypoint is not an input point");
            indices.push_back(it->second);
            response.push_back(static_cast<float>(
                saliency(pc, tree, p, salient, static_cast<int>(min_neighbors))));
        }
        return keypoints::keypoints_at(input, indices, response);
    }
};

PCB_REGISTER_DETECTOR(
    "iss_open3d", IssOpen3d, 1,
    "ISS keypoints, Open3D ComputeISSKeypoints (covariance about the mean); response = l3",
    param("salient_radius_m", 0.1, at_least(0.0),
          "neighbourhood of the covariance; 0 (with non_max_radius_m) = 6 x model resolution", "m"),
    param("non_max_radius_m", 0.05, at_least(0.0),
          "non-maximum suppression radius; 0 (with salient_radius_m) = 4 x model resolution", "m"),
    param("gamma_21", 0.975, positive(), "upper bound on l2 / l1"),
    param("gamma_32", 0.975, positive(), "upper bound on l3 / l2"),
    param("min_neighbors", 5, at_least(1),
          "fewest points within either radius for a point to count", "points"));

}  // namespace
}  // namespace pcb
