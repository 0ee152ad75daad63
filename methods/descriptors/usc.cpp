// usc: PCL UniqueShapeContext (Tombari et al., 3DOR 2010), 1960 values: 10 log-spaced radial x
// 14 elevation x 14 azimuth bins from minimal_radius_m to radius_m, each neighbour weighted by
// the inverse of its local density (points within point_density_radius_m) and the bin volume.
// Uses no normals: its frame is PCL's SHOT LRF (radius local_radius_m; deterministic, no random
// sign choice), so every finite keypoint is described, at its own position over the finite
// input points. A keypoint whose frame is undefined (fewer than 5 neighbours) gets NaN from PCL,
// kept as a NaN row. PCL's class is single-threaded: the result does not depend on threads.
#include <pcl/features/usc.h>

#include <string>

#include "core/error.hpp"
#include "core/registry.hpp"
#include "methods/descriptors/descriptor_common.hpp"

namespace pcb {
namespace {

constexpr int kDim = 1960;

struct Usc final : Descriptor {
    double radius_m, minimal_radius_m, point_density_radius_m, local_radius_m;
    explicit Usc(const Params& p)
        : radius_m(p.real("radius_m")),
          minimal_radius_m(p.real("minimal_radius_m")),
          point_density_radius_m(p.real("point_density_radius_m")),
          local_radius_m(p.real("local_radius_m") > 0.0 ? p.real("local_radius_m") : radius_m) {
        if (!(minimal_radius_m < radius_m))
            throw Error("usc: minimal_radius_m (" + std::to_string(minimal_radius_m) +
                        ") must be smaller than radius_m (" + std::to_string(radius_m) + ")");
    }

    Features describe(const Cloud& cloud, const Keypoints& kp, Context&) const override {
        check_describe_input("usc", cloud, kp);
        Features out = nan_features("usc", kDim, kp.size());
        if (kp.size() == 0) return out;
        const Surface s = make_surface(cloud, nullptr);
        std::vector<size_t> which;
        for (size_t k = 0; k < kp.size(); ++k)
            if (s.size() > 0 && is_finite(kp.points[k])) which.push_back(k);
        if (which.empty()) return out;

        pcl::UniqueShapeContext<pcl::PointXYZ, pcl::UniqueShapeContext1960, pcl::ReferenceFrame>
            est;
        est.setInputCloud(keypoint_cloud(kp, which));
        est.setSearchSurface(s.xyz);
        est.setSearchMethod(s.tree);
        est.setRadiusSearch(radius_m);
        est.setMinimalRadius(minimal_radius_m);
        est.setPointDensityRadius(point_density_radius_m);
        est.setLocalRadius(local_radius_m);
        pcl::PointCloud<pcl::UniqueShapeContext1960> pc;
        est.compute(pc);
        if (pc.size() != which.size()) throw Error("usc: PCL UniqueShapeContext failed");
        copy_rows(
            pc, which, [](const pcl::UniqueShapeContext1960& d) { return d.descriptor; }, out);
        nan_incomplete_rows(out);
        return out;
    }
};

PCB_REGISTER_DESCRIPTOR("usc", Usc, 1,
                        "PCL UniqueShapeContext: 1960-bin 3D shape context in a unique local frame",
                        param("radius_m", 0.25, positive(), "outer radius of the support sphere",
                              "m"),
                        param("minimal_radius_m", 0.025, positive(),
                              "inner radius of the log-spaced radial bins (< radius_m)", "m"),
                        param("point_density_radius_m", 0.05, positive(),
                              "radius of the local point density that weights each neighbour", "m"),
                        param("local_radius_m", 0.0, at_least(0.0),
                              "radius of the SHOT local reference frame; 0: radius_m", "m"));

}  // namespace
}  // namespace pcb
