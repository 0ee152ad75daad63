// fpfh_open3d: Open3D 0.16 pipelines::registration::ComputeFPFHFeature, the peer of `fpfh`.
// Open3D 0.16 computes the FPFH of every point of the cloud it is given (no keypoint subset), so
// it runs on the whole search surface (descriptor_common.hpp: finite points with a defined
// normal, the same normals `fpfh` uses) and each keypoint takes the row of the surface point
// that stands for it: its source point, or for source_index -1 the nearest surface point (so
// such a keypoint is described at that point, not at its own position).
//
// Relation to `fpfh` (Open3D's Feature.cpp): the same pair features (Rusu's f1..f3 with the same
// swap rule) and 11-bin quantisation, the same 1/d^2 weights and per-part normalisation to 100,
// but Open3D then adds the point's own SPFH, as in the paper (PCL leaves it out): with max_nn
// not binding and the keypoint an input point, fpfh_open3d = fpfh + SPFH(p), each 11-bin part
// summing to 200 instead of 100 (tests/test_descriptors.cpp checks this). KDTreeSearchParamHybrid
// keeps only the max_nn nearest within radius_m. A point with no neighbour but itself gets a zero
// row from Open3D, returned as NaN. Open3D's loops run over points independently under its own
// OpenMP thread count: the result does not depend on threads.
#include <open3d/geometry/KDTreeSearchParam.h>
#include <open3d/geometry/PointCloud.h>
#include <open3d/pipelines/registration/Feature.h>

#include <limits>
#include <string>

#include "core/error.hpp"
#include "core/registry.hpp"
#include "methods/descriptors/descriptor_common.hpp"

namespace pcb {
namespace {

constexpr int kDim = 33;

struct FpfhOpen3d final : Descriptor {
    double radius_m, normal_radius_m;
    int max_nn;
    explicit FpfhOpen3d(const Params& p)
        : radius_m(p.real("radius_m")),
          normal_radius_m(p.real("normal_radius_m")),
          max_nn(static_cast<int>(p.integer("max_nn"))) {}

    Features describe(const Cloud& cloud, const Keypoints& kp, Context& ctx) const override {
        check_describe_input("fpfh_open3d", cloud, kp);
        Features out = nan_features("fpfh_open3d", kDim, kp.size());
        if (kp.size() == 0) return out;
        const auto normals = unit_normals(cloud, normal_radius_m, ctx.threads);
        const Surface s = make_surface(cloud, &normals);
        const auto sidx = keypoint_surface_index(s, kp);
        if (s.size() == 0) return out;

        open3d::geometry::PointCloud pc;
        pc.points_.reserve(s.size());
        pc.normals_.reserve(s.size());
        for (size_t i = 0; i < s.size(); ++i) {
            const auto& p = (*s.xyz)[i];
            const auto& n = (*s.normals)[i];
            pc.points_.emplace_back(p.x, p.y, p.z);
            pc.normals_.emplace_back(n.normal_x, n.normal_y, n.normal_z);
        }
        const auto feature = open3d::pipelines::registration::ComputeFPFHFeature(
            pc, open3d::geometry::KDTreeSearchParamHybrid(radius_m, max_nn));
        if (!feature || feature->Dimension() != kDim ||
            feature->Num() != static_cast<size_t>(s.size()))
            throw Error("fpfh_open3d: Open3D ComputeFPFHFeature failed");

        for (size_t k = 0; k < kp.size(); ++k) {
            if (sidx[k] < 0) continue;
            const auto col = feature->data_.col(sidx[k]);
            for (int d = 0; d < kDim; ++d)
                out.data[k * kDim + static_cast<size_t>(d)] = static_cast<float>(col[d]);
        }
        nan_zero_rows(out);  // no neighbour: Open3D's zero row
        nan_incomplete_rows(out);
        return out;
    }
};

PCB_REGISTER_DESCRIPTOR(
    "fpfh_open3d", FpfhOpen3d, 1,
    "Open3D ComputeFPFHFeature: 33-bin FPFH (own SPFH included) at each keypoint's input point",
    param("radius_m", 0.25, positive(), "feature radius: neighbours whose SPFH enter the FPFH",
          "m"),
    param("max_nn", 100, at_least(2),
          "at most this many nearest neighbours within radius_m (Open3D's hybrid search)",
          "points"),
    normal_radius_param());

}  // namespace
}  // namespace pcb
