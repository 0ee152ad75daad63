// harris3d_pcl: PCL 1.13 HarrisKeypoint3D<PointXYZ, PointXYZI, Normal>, the peer of our kernel
// `harris3d` (methods/detectors/harris3d.cpp, the same definition; tests/test_harris_kernel.cpp).
// At each point the covariance C of the unit normals within radius_m (non-finite normals skipped)
// gives the response, PCL's formulas (impl/harris_3d.hpp): harris = 0.04 + det C - 0.04 tr(C)^2
// (PCL's k = 0.04, with its constant offset), noble = det C / tr C, lowe = det C / tr(C)^2, tomasi
// = smallest eigenvalue of C, curvature = the surface variation l0 / (l0 + l1 + l2) of the point
// covariance over normal_radius_m. All are unitless; a cube corner (three orthogonal faces) scores
// high, planes and ridges ~0.
//
// Normals: the cloud's own when it has them, else PCL NormalEstimationOMP over normal_radius_m
// (methods/common/normals.hpp); curvature is always estimated (no cloud carries it).
// non_max_suppression: PCL keeps a point whose response is >= threshold and no neighbour within
// radius_m has a larger one (equal responses all survive). Without it PCL returns every point;
// this adapter then applies the threshold itself, so `threshold` means the same in both modes.
// Source index: the detected input point. refine: PCL moves each corner to the least-squares
// intersection of its neighbours' tangent planes (up to 10 iterations); positions are then not
// input points and source_index is -1.
// Threads: responses are per point and the same for any thread count; PCL's suppression loop
// appends survivors under an OpenMP critical section (order depends on threads), so the output
// is sorted by source index (refined corners: by the index they started from).
#include <pcl/features/normal_3d_omp.h>
#include <pcl/keypoints/harris_3d.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>
#include <utility>
#include <vector>

#include "core/convert_pcl.hpp"
#include "core/error.hpp"
#include "core/registry.hpp"
#include "methods/common/normals.hpp"
#include "methods/detectors/keypoint_util.hpp"

namespace pcb {
namespace {

using Harris = pcl::HarrisKeypoint3D<pcl::PointXYZ, pcl::PointXYZI, pcl::Normal>;

// The response names, in the order the schema lists them, and PCL's method for each.
const std::vector<std::pair<std::string, Harris::ResponseMethod>>& responses() {
    static const std::vector<std::pair<std::string, Harris::ResponseMethod>> r = {
        {"harris", Harris::HARRIS},
        {"noble", Harris::NOBLE},
        {"lowe", Harris::LOWE},
        {"tomasi", Harris::TOMASI},
        {"curvature", Harris::CURVATURE}};
    return r;
}

Harris::ResponseMethod method_of(const std::string& name) {
    for (const auto& r : responses())
        if (r.first == name) return r.second;
    // Unreachable through the schema (keypoints::harris_params()'s choices): an invariant.
    throw Error("harris3d_pcl: internal error: response '" + name + "' has no PCL method");
}

// PCL normals (with curvature when asked for) for the finite part of the cloud.
pcl::PointCloud<pcl::Normal>::Ptr pcl_normals(const Cloud& cloud,
                                              const pcl::PointCloud<pcl::PointXYZ>::Ptr& pc,
                                              double radius_m, bool curvature, int threads) {
    auto out = std::make_shared<pcl::PointCloud<pcl::Normal>>();
    if (curvature) {
        pcl::NormalEstimationOMP<pcl::PointXYZ, pcl::Normal> ne(
            static_cast<unsigned>(std::max(1, threads)));
        ne.setInputCloud(pc);
        ne.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
        ne.setRadiusSearch(radius_m);
        ne.compute(*out);
    } else {
        out->resize(cloud.size());
    }
    const std::vector<Vec3f> normals = normals_for(cloud, NormalOptions{radius_m}, threads);
    for (size_t i = 0; i < cloud.size(); ++i) {
        (*out)[i].normal_x = normals[i].x();
        (*out)[i].normal_y = normals[i].y();
        (*out)[i].normal_z = normals[i].z();
    }
    return out;
}

struct Harris3dPcl final : Detector {
    static constexpr bool kSeedFree = true;  // no use of Context::seed
    Harris::ResponseMethod method;
    double radius_m, normal_radius_m, threshold;
    bool non_max_suppression, refine;

    explicit Harris3dPcl(const Params& p)
        : method(method_of(p.str("response"))),
          radius_m(p.real("radius_m")),
          normal_radius_m(p.real("normal_radius_m")),
          threshold(p.real("threshold")),
          non_max_suppression(p.boolean("non_max_suppression")),
          refine(p.boolean("refine")) {
        if (refine && !non_max_suppression)
            throw Error("harris3d_pcl: refine needs non_max_suppression (PCL refines only then)");
    }

    Keypoints detect(const Cloud& input, Context& ctx) const override {
        const keypoints::FinitePart part = keypoints::finite_part(input, "harris3d_pcl");
        const auto pc = to_pcl_xyz(part.cloud);
        Harris harris(method, static_cast<float>(radius_m), static_cast<float>(threshold));
        harris.setInputCloud(pc);
        harris.setNormals(
            pcl_normals(part.cloud, pc, normal_radius_m, method == Harris::CURVATURE, ctx.threads));
        harris.setNonMaxSupression(non_max_suppression);
        harris.setRefine(refine);
        harris.setNumberOfThreads(static_cast<unsigned>(std::max(1, ctx.threads)));
        pcl::PointCloud<pcl::PointXYZI> out;
        harris.compute(out);
        const pcl::Indices& found = harris.getKeypointsIndices()->indices;
        if (found.size() != out.size())
            throw Error("harris3d_pcl: PCL returned mismatched indices");

        std::vector<size_t> order(out.size());
        std::iota(order.begin(), order.end(), size_t{0});
        std::sort(order.begin(), order.end(),
                  [&](size_t a, size_t b) { return found[a] < found[b]; });
        Keypoints kp;
        for (const size_t j : order) {
            const float r = out[j].intensity;
            if (!std::isfinite(r) || r < threshold) continue;
            const int64_t source = part.source[static_cast<size_t>(found[j])];
            kp.points.push_back(refine ? Vec3f(out[j].x, out[j].y, out[j].z)
                                       : input.points[static_cast<size_t>(source)]);
            kp.source_index.push_back(refine ? -1 : source);
            kp.response.push_back(r);
        }
        return kp;
    }
};

std::vector<ParamSpec> pcl_params() {
    std::vector<ParamSpec> p = keypoints::harris_params();
    p.push_back(param("refine", false,
                      "move corners to the tangent planes' least-squares intersection "
                      "(source_index -1)"));
    return p;
}

const bool registered = register_method<DetectorFactory, Harris3dPcl>(
    "harris3d_pcl", 1,
    "PCL HarrisKeypoint3D on the covariance of the normals within radius_m (the peer of harris3d)",
    pcl_params(), __FILE__);

}  // namespace
}  // namespace pcb
