// iss: Intrinsic Shape Signatures keypoints (Zhong 2009) with PCL 1.13's ISSKeypoint3D: its
// parameter checks, its neighbour search and its scatter matrix (getScatterMatrix: the sum over
// the neighbours within salient_radius_m of (q - p)(q - p)^T about the query point p, zero below
// min_neighbors). Eigenvalues l1 >= l2 >= l3; a point is salient when l2/l1 < gamma_21 and
// l3/l2 < gamma_32, its saliency is l3, and keypoints are the salient points with at least
// min_neighbors points within non_max_radius_m none of which has a larger l3.
// response = l3 (m^2, PCL's third_eigen_value_; the ISS saliency). source_index = the point.
//
// PCL's own detection loop (impl/iss_3d.hpp) is replaced by a port of it, because in 1.13 a
// point whose smallest eigenvalue rounds below zero (common on planes) leaves its ratios
// uninitialised (new double[] is read unset), and its per-thread scratch makes results depend
// on the thread count. The port skips such points (not salient) and is otherwise PCL's maths.
// It runs in two passes over chunks of 512 indices on ctx.threads threads (saliencies, then
// non-max suppression on the final saliencies); every point's numbers come from its own
// neighbour search and summation, so the output does not depend on the thread count. Boundary
// removal (PCL's border_radius) is not offered (PCL's default, 0, disables it).
#include <pcl/keypoints/iss_3d.h>

#include <Eigen/Eigenvalues>
#include <cmath>

#include "core/convert_pcl.hpp"
#include "core/error.hpp"
#include "core/parallel.hpp"
#include "core/registry.hpp"
#include "methods/detectors/keypoint_util.hpp"

namespace pcb {
namespace {

class IssPort final : public pcl::ISSKeypoint3D<pcl::PointXYZ, pcl::PointXYZ> {
public:
    std::vector<double> saliency;  // l3 of salient points, else 0
    pcl::Indices found;            // keypoints, ascending
    int threads = 1;

protected:
    void detectKeypoints(PointCloudOut& output) override {
        const size_t n = input_->size();
        saliency.assign(n, 0.0);
        found.clear();
        // Chunks of 512 points taken by the threads as they free up: neighbourhood sizes vary
        // across a scan, so one contiguous range per thread left one thread idle.
        constexpr size_t kChunk = 512;
        const int parts = threads_for(n, threads, 256);
        // Pass 1: every point's saliency, each from its own neighbourhood (no shared scratch).
        parallel_chunks(n, parts, kChunk, [&](size_t lo, size_t hi, size_t) {
            for (size_t i = lo; i < hi; ++i) {
                Eigen::Matrix3d cov;
                getScatterMatrix(static_cast<int>(i), cov);
                const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(cov,
                                                                            Eigen::EigenvaluesOnly);
                const double e1 = solver.eigenvalues()[2], e2 = solver.eigenvalues()[1],
                             e3 = solver.eigenvalues()[0];
                if (!std::isfinite(e1) || !std::isfinite(e2) || !std::isfinite(e3) || e3 < 0.0)
                    continue;
                // A zero matrix gives 0/0 = NaN ratios, which fail both tests (as in PCL).
                if (e2 / e1 < gamma_21_ && e3 / e2 < gamma_32_) saliency[i] = e3;
            }
        });
        // Pass 2 reads the final saliencies; each chunk keeps its maxima, joined in chunk order
        // (ascending, as single-threaded).
        std::vector<pcl::Indices> part_found((n + kChunk - 1) / kChunk);
        parallel_chunks(n, parts, kChunk, [&](size_t lo, size_t hi, size_t part) {
            pcl::Indices nn;
            std::vector<float> sq_dist;
            for (size_t i = lo; i < hi; ++i) {
                const double s = saliency[i];
                if (!(s > 0.0)) continue;
                searchForNeighbors(static_cast<pcl::index_t>(i), non_max_radius_, nn, sq_dist);
                if (static_cast<int>(nn.size()) < min_neighbors_) continue;
                bool is_max = true;
                for (const auto j : nn) is_max = is_max && !(s < saliency[static_cast<size_t>(j)]);
                if (is_max) part_found[part].push_back(static_cast<pcl::index_t>(i));
            }
        });
        for (const auto& f : part_found) found.insert(found.end(), f.begin(), f.end());
        output.clear();
        for (const auto i : found) output.push_back((*input_)[static_cast<size_t>(i)]);
    }
};

struct Iss final : Detector, keypoints::IssParams {
    static constexpr bool kSeedFree = true;  // no use of Context::seed
    explicit Iss(const Params& p) : IssParams(p) {}

    Keypoints detect(const Cloud& input, Context& ctx) const override {
        const keypoints::FinitePart part = keypoints::finite_part(input, "iss");
        IssPort iss;
        iss.setInputCloud(to_pcl_xyz(part.cloud));
        iss.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
        iss.setSalientRadius(salient_radius_m);
        iss.setNonMaxRadius(non_max_radius_m);
        iss.setThreshold21(gamma_21);
        iss.setThreshold32(gamma_32);
        iss.setMinNeighbors(static_cast<int>(min_neighbors));
        iss.setNumberOfThreads(1);  // PCL's own loop is replaced; ours splits over ctx.threads
        iss.threads = ctx.threads;
        pcl::PointCloud<pcl::PointXYZ> out;
        iss.compute(out);
        std::vector<int64_t> indices;
        std::vector<float> response;
        for (const auto i : iss.found) {
            indices.push_back(part.source[static_cast<size_t>(i)]);
            response.push_back(static_cast<float>(iss.saliency[static_cast<size_t>(i)]));
        }
        return keypoints::keypoints_at(input, indices, response);
    }
};

PCB_REGISTER_DETECTOR(
    "iss", Iss, 1, "ISS keypoints (Zhong 2009), PCL ISSKeypoint3D; response = smallest eigenvalue",
    param("salient_radius_m", 0.1, positive(), "neighbourhood of the scatter matrix", "m"),
    param("non_max_radius_m", 0.05, positive(), "non-maximum suppression radius", "m"),
    param("gamma_21", 0.975, positive(), "upper bound on l2 / l1"),
    param("gamma_32", 0.975, positive(), "upper bound on l3 / l2"),
    param("min_neighbors", 5, at_least(1),
          "fewest points within either radius for a point to count", "points"));

}  // namespace
}  // namespace pcb
