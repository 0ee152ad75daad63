// ransac_open3d: Open3D 0.16's RegistrationRANSACBasedOnCorrespondence on our putative matches
// (the same 1-NN / mutual / ratio matching as `ransac`), point-to-point SVD without scale,
// ransac_n = 3, RANSACConvergenceCriteria(max_iterations, confidence), with the pre-checkers of
// Open3D's global-registration examples (edge length, distance).
//
// Differences from `ransac` (cpp/open3d/pipelines/registration/Registration.cpp, 0.16): a
// hypothesis is scored by Open3D's fitness (the share of source keypoints whose nearest target
// keypoint lies within the threshold, not the matches), the 3 samples may repeat, the early stop
// N = log(1 - confidence) / log(1 - fitness^3) uses that geometric fitness (so on LiDAR pairs,
// whose keypoint clouds overlap widely under wrong transforms too, it stops after a few hundred
// trials where the matches' inlier ratio would ask for thousands), and the best hypothesis is
// returned without a refit. Without the checkers, a street's 180-degree-turned hypotheses win.
// Open3D does not expose the number of trials, so ransac_iterations is 0. `inliers` counts the
// matches within inlier_threshold_m under the returned T, as `ransac` does.
//
// Determinism: Open3D draws from one process-wide generator (utility::random::Seed) and runs the
// trials under `omp parallel`, whose draws interleave by thread timing. The adapter seeds it from
// ctx.seed and runs Open3D on one OpenMP thread (the calling thread's count, restored after)
// under a process-wide mutex, so runs are reproducible and independent of ctx.threads; concurrent
// runs of this peer in one process wait for each other.
#include <open3d/geometry/PointCloud.h>
#include <open3d/pipelines/registration/Registration.h>
#include <open3d/utility/Random.h>

#include <mutex>

#include "core/omp_scope.hpp"
#include "core/registry.hpp"
#include "kernels/ransac/ransac.hpp"

namespace pcb {
namespace {

namespace reg = open3d::pipelines::registration;

open3d::geometry::PointCloud to_o3d(const std::vector<Vec3f>& points) {
    open3d::geometry::PointCloud pc;
    pc.points_.reserve(points.size());
    for (const auto& p : points) pc.points_.push_back(p.cast<double>());
    return pc;
}

struct RansacOpen3d final : Aligner {
    double inlier_threshold_m, confidence, edge_length_ratio;
    int64_t max_iterations;
    ransac::MatchOptions match;
    explicit RansacOpen3d(const Params& p)
        : inlier_threshold_m(p.real("inlier_threshold_m")),
          confidence(p.real("confidence")),
          edge_length_ratio(p.real("edge_length_ratio")),
          max_iterations(p.integer("max_iterations")) {
        match.mutual = p.boolean("mutual");
        match.ratio = p.real("ratio");
    }

    Alignment align(const View& source, const View& target, const Pose& initial,
                    Context& ctx) const override {
        const auto pairs =
            ransac::matched_pairs(source, target, match, ctx.threads, "ransac_open3d");
        Alignment a;
        a.correspondences = static_cast<int64_t>(pairs.matches.size());
        a.ransac_iterations = 0;  // not exposed by Open3D
        a.T_target_source = initial;
        a.converged = false;
        if (pairs.matches.size() < 3) return a;
        reg::CorrespondenceSet corres;
        for (const auto& m : pairs.matches)
            corres.emplace_back(static_cast<int>(m.source), static_cast<int>(m.target));
        const auto src = to_o3d(source.keypoints->points), dst = to_o3d(target.keypoints->points);
        reg::RegistrationResult r;
        {
            static std::mutex open3d_random;
            const std::lock_guard<std::mutex> lock(open3d_random);
            const OmpThreadsScope one_thread(1);
            open3d::utility::random::Seed(static_cast<int>(ctx.seed & 0x7fffffffu));
            // The pre-checkers of Open3D's own global-registration examples: a sample's edges
            // must agree in length and its points must align within the threshold.
            const reg::CorrespondenceCheckerBasedOnEdgeLength edges(edge_length_ratio);
            const reg::CorrespondenceCheckerBasedOnDistance distance(inlier_threshold_m);
            std::vector<std::reference_wrapper<const reg::CorrespondenceChecker>> checkers;
            if (edge_length_ratio > 0) checkers.push_back(edges);
            checkers.push_back(distance);
            r = reg::RegistrationRANSACBasedOnCorrespondence(
                src, dst, corres, inlier_threshold_m,
                reg::TransformationEstimationPointToPoint(false), 3, checkers,
                reg::RANSACConvergenceCriteria(static_cast<int>(max_iterations), confidence));
        }
        if (r.correspondence_set_.size() < 3) return a;
        a.T_target_source.matrix() = r.transformation_;
        a.inliers =
            ransac::count_inliers(pairs.src, pairs.dst, a.T_target_source, inlier_threshold_m);
        a.converged = true;
        return a;
    }
};

// The defaults are those of the `ransac` peer (kernels/ransac/ransac.hpp), written once there.
const ransac::Options kOptions;
const ransac::MatchOptions kMatch;

PCB_REGISTER_ALIGNER(
    "ransac_open3d", RansacOpen3d, 1,
    "Open3D RegistrationRANSACBasedOnCorrespondence on the 1-NN feature matches (peer of ransac)",
    param("inlier_threshold_m", kOptions.inlier_threshold_m, positive(),
          "Open3D max_correspondence_distance; also the inlier test of the reported count", "m"),
    param("confidence", kOptions.confidence, in_open_closed(0.0, 1.0),
          "Open3D RANSACConvergenceCriteria"),
    param("max_iterations", static_cast<int>(kOptions.max_iterations), in_range(1, 2147483647),
          "trials at most", "trials"),
    param("edge_length_ratio", 0.9, in_range(0.0, 1.0),
          "CorrespondenceCheckerBasedOnEdgeLength: a sample's matching edges must agree within "
          "this ratio (0 = no edge check); the distance checker (inlier_threshold_m) is always on"),
    param("mutual", kMatch.mutual, "keep a match only when it is also the target's 1-NN"),
    param("ratio", kMatch.ratio, in_range(0.0, 1.0),
          "Lowe's ratio test: keep when d1 < ratio * d2 (Euclidean); 0 = off"));

}  // namespace
}  // namespace pcb
