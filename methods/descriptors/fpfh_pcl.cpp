// fpfh_pcl: PCL FPFHEstimationOMP (Rusu et al., ICRA 2009), 33 bins (11 per angle f1, f2, f3):
// the peer of our own kernel, `fpfh` (kernels/fpfh), which follows the same definition.
// Described at the keypoint positions over the search surface (descriptor_common.hpp): PCL
// computes the SPFH of every surface point within radius_m of a keypoint, then the FPFH as their
// 1/d^2-weighted sum (PCL leaves out the query's own SPFH; each 11-bin part sums to 100).
// A keypoint with no surface neighbour within radius_m but itself gets zeros from PCL (its
// normalisation skips empty parts): returned as a NaN row, as one with no neighbour at all.
// Each SPFH and each FPFH is computed independently: the result does not depend on threads.
#include <pcl/features/fpfh_omp.h>

#include <algorithm>
#include <string>

#include "core/error.hpp"
#include "core/registry.hpp"
#include "methods/descriptors/descriptor_common.hpp"

namespace pcb {
namespace {

constexpr int kDim = 33;

struct FpfhPcl final : Descriptor {
    double radius_m, normal_radius_m;
    explicit FpfhPcl(const Params& p)
        : radius_m(p.real("radius_m")), normal_radius_m(p.real("normal_radius_m")) {}

    Features describe(const Cloud& cloud, const Keypoints& kp, Context& ctx) const override {
        check_describe_input("fpfh_pcl", cloud, kp);
        Features out = nan_features("fpfh_pcl", kDim, kp.size());
        if (kp.size() == 0) return out;
        const auto normals = unit_normals(cloud, normal_radius_m, ctx.threads);
        const Surface surface = make_surface(cloud, &normals);
        const auto which = described_keypoints(keypoint_surface_index(surface, kp));
        if (which.empty()) return out;

        pcl::FPFHEstimationOMP<pcl::PointXYZ, pcl::Normal, pcl::FPFHSignature33> est(
            static_cast<unsigned>(std::max(1, ctx.threads)));
        est.setInputCloud(keypoint_cloud(kp, which));
        est.setSearchSurface(surface.xyz);
        est.setInputNormals(surface.normals);
        est.setSearchMethod(surface.tree);
        est.setRadiusSearch(radius_m);
        pcl::PointCloud<pcl::FPFHSignature33> pc;
        est.compute(pc);
        if (pc.size() != which.size()) throw Error("fpfh_pcl: PCL FPFHEstimationOMP failed");
        copy_rows(
            pc, which, [](const pcl::FPFHSignature33& s) { return s.histogram; }, out);
        nan_zero_rows(out);  // PCL leaves zeros (not NaN) when no neighbour but itself
        nan_incomplete_rows(out);
        return out;
    }
};

PCB_REGISTER_DESCRIPTOR(
    "fpfh_pcl", FpfhPcl, 1,
    "PCL FPFHEstimationOMP: 33-bin Fast Point Feature Histogram at each keypoint (the peer of "
    "fpfh)",
    param("radius_m", 0.25, positive(), "feature radius: neighbours whose SPFH enter the FPFH",
          "m"),
    normal_radius_param());

}  // namespace
}  // namespace pcb
