// icp: refinement of `initial` on the full clouds (View::cloud), PCL 1.13's
// IterativeClosestPoint (point_to_point: SVD on nearest-neighbour pairs within
// max_correspondence_distance_m) or IterativeClosestPointWithNormals (point_to_plane: linear
// least squares on the target's normals; the cloud's own normals, else estimated with
// normals_for(normal_radius_m)). Stops after max_iterations or when the transform changes by
// less than transformation_epsilon (PCL's squared-change criterion). Reported: `correspondences`
// = source points with a target point within max_correspondence_distance_m under `initial`,
// `inliers` = the same under the answer, ransac_iterations = 0, converged = PCL's hasConverged().
// Single-threaded PCL code, deterministic; normal estimation does not depend on ctx.threads.
// GCC 12 reports -Warray-bounds false positives in Eigen's SSE loads inlined from PCL's
// registration templates (xmmintrin.h); silenced for PCL's headers only.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Warray-bounds"
#include <pcl/registration/icp.h>
#pragma GCC diagnostic pop

#include <string>

#include "core/error.hpp"
#include "core/knn.hpp"
#include "core/registry.hpp"
#include "methods/common/normals.hpp"

namespace pcb {
namespace {

// Positions and normals (when the cloud has them) of the finite points.
Cloud finite_only(const Cloud& c) {
    Cloud out = finite_points(c);
    out.colors.clear();
    out.intensity.clear();
    return out;
}

int64_t within(const std::vector<Vec3f>& source, const KdTree& target, const Pose& T, double max_m,
               int threads) {
    std::vector<Vec3f> moved;
    moved.reserve(source.size());
    for (const auto& p : source) moved.push_back((T * p.cast<double>()).cast<float>());
    int64_t n = 0;
    for (const double d : nn_distances(moved, target, threads)) n += d <= max_m;
    return n;
}

pcl::PointCloud<pcl::PointNormal>::Ptr to_point_normal(const Cloud& c,
                                                       const std::vector<Vec3f>& normals) {
    auto out = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
    for (size_t i = 0; i < c.size(); ++i) {
        if (!normals[i].allFinite()) continue;  // no plane to project on
        pcl::PointNormal p;
        p.getVector3fMap() = c.points[i];
        p.getNormalVector3fMap() = normals[i];
        out->push_back(p);
    }
    return out;
}

pcl::PointCloud<pcl::PointXYZ>::Ptr to_xyz(const Cloud& c) {
    auto out = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
    for (const auto& p : c.points) out->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
    return out;
}

struct Icp final : Aligner {
    double max_distance_m, epsilon, normal_radius_m;
    int max_iterations;
    bool point_to_plane;
    explicit Icp(const Params& p)
        : max_distance_m(p.real("max_correspondence_distance_m")),
          epsilon(p.real("transformation_epsilon")),
          normal_radius_m(p.real("normal_radius_m")),
          max_iterations(static_cast<int>(p.integer("max_iterations"))),
          point_to_plane(p.str("method") == "point_to_plane") {}

    template <class Reg, class CloudPtr>
    std::pair<bool, Pose> run(Reg& icp, const CloudPtr& src, const CloudPtr& dst,
                              const Pose& initial) const {
        icp.setInputSource(src);
        icp.setInputTarget(dst);
        icp.setMaxCorrespondenceDistance(max_distance_m);
        icp.setMaximumIterations(max_iterations);
        icp.setTransformationEpsilon(epsilon);
        typename CloudPtr::element_type aligned;
        icp.align(aligned, initial.matrix().cast<float>());
        Pose T = Pose::Identity();
        T.matrix() = icp.getFinalTransformation().template cast<double>();
        return {icp.hasConverged(), T};
    }

    Alignment align(const View& source, const View& target, const Pose& initial,
                    Context& ctx) const override {
        if (!source.cloud || !target.cloud) throw Error("icp: needs both views' clouds");
        const Cloud src = finite_only(*source.cloud), dst = finite_only(*target.cloud);
        if (src.size() < 3 || dst.size() < 3) throw Error("icp: a cloud has fewer than 3 points");
        std::pair<bool, Pose> r;
        if (point_to_plane) {
            // PCL's point-to-plane uses the target's normals; the source's ride along.
            const NormalOptions opt{normal_radius_m};
            pcl::IterativeClosestPointWithNormals<pcl::PointNormal, pcl::PointNormal> icp;
            r = run(icp, to_point_normal(src, normals_for(src, opt, ctx.threads)),
                    to_point_normal(dst, normals_for(dst, opt, ctx.threads)), initial);
        } else {
            pcl::IterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> icp;
            r = run(icp, to_xyz(src), to_xyz(dst), initial);
        }
        const KdTree tree(dst.points);
        Alignment a;
        a.T_target_source = r.first ? r.second : initial;
        a.converged = r.first;
        a.correspondences = within(src.points, tree, initial, max_distance_m, ctx.threads);
        a.inliers = within(src.points, tree, a.T_target_source, max_distance_m, ctx.threads);
        return a;
    }
};

PCB_REGISTER_ALIGNER(
    "icp", Icp, 1, "PCL ICP refinement of the previous aligner's pose on the full clouds",
    param("max_correspondence_distance_m", 1.0, positive(),
          "pairs farther apart are ignored (and not counted as inliers)", "m"),
    param("max_iterations", 50, at_least(1), "ICP iterations at most", "iterations"),
    param("transformation_epsilon", 1e-8, at_least(0.0),
          "stop when the squared change of the transform falls below this (PCL)"),
    param("method", "point_to_point", one_of({"point_to_point", "point_to_plane"}),
          "point_to_plane uses the target's normals (estimated when the cloud has none)"),
    param("normal_radius_m", 0.1, positive(), "radius of normal estimation (point_to_plane)", "m"));

}  // namespace
}  // namespace pcb
