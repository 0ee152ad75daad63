// voxel_grid_pcl: PCL's VoxelGrid (centroid of the points in each voxel; normals averaged and
// renormalised, colours averaged and truncated, intensity averaged). Output order is PCL's
// (sorted by voxel index), deterministic. Non-finite points are ignored (the cloud is handed
// over as non-dense). Where PCL would return the input unchanged (int32 voxel-index overflow)
// this throws. voxel_grid is the fast twin with the same cells and centroids.
#include <pcl/filters/voxel_grid.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <string>

#include "core/convert_pcl.hpp"
#include "core/error.hpp"
#include "core/registry.hpp"
#include "methods/filters/filter_util.hpp"

namespace pcb {
namespace {

// PCL prints a warning and returns the input unchanged when its voxel count overflows int32:
// refuse instead, with PCL's own test in float (int64((max - min) * inv) + 1 per axis, product >
// INT32_MAX), so this throws exactly when PCL would fall back. Cell numbers beyond int32 (PCL's
// int casts would be undefined there) are refused too. Throws when no point is finite.
void check_voxel_count(const Cloud& input, double leaf_m) {
    Vec3f lo, hi;
    if (!finite_bounds(input.points, lo, hi))
        throw Error("voxel_grid_pcl: the cloud has no finite point");
    const float inv = 1.0f / static_cast<float>(leaf_m), limit = 2147483648.0f;
    double count = 1.0;
    bool in_range = true;
    for (int d = 0; d < 3; ++d) {
        const float extent = (hi[d] - lo[d]) * inv;
        in_range = in_range && extent < limit && std::abs(lo[d] * inv) < limit &&
                   std::abs(hi[d] * inv) < limit;
        if (in_range) count *= static_cast<double>(static_cast<int64_t>(extent) + 1);
    }
    if (!in_range || count > static_cast<double>(std::numeric_limits<int32_t>::max()))
        throw Error("voxel_grid_pcl: leaf_m = " + std::to_string(leaf_m) +
                    " gives more voxels than PCL's int32 index allows for this cloud's extent "
                    "(PCL would return the input unchanged); use a larger leaf_m");
}

template <class P>
typename pcl::PointCloud<P>::Ptr voxelize(const typename pcl::PointCloud<P>::Ptr& in, float leaf,
                                          int min_points) {
    pcl::VoxelGrid<P> grid;
    in->is_dense = false;  // skip non-finite points, as voxel_grid does
    grid.setInputCloud(in);
    grid.setLeafSize(leaf, leaf, leaf);
    grid.setMinimumPointsNumberPerVoxel(static_cast<unsigned>(min_points));
    auto out = std::make_shared<pcl::PointCloud<P>>();
    grid.filter(*out);
    return out;
}

struct VoxelGridPcl final : CloudStage {
    double leaf_m;
    int64_t min_points;
    explicit VoxelGridPcl(const Params& p)
        : leaf_m(p.real("leaf_m")), min_points(p.integer("min_points")) {}

    Cloud apply(const Cloud& input, Context&) const override {
        if (input.empty()) throw Error("voxel_grid_pcl: empty input cloud");
        check_voxel_count(input, leaf_m);
        const auto leaf = static_cast<float>(leaf_m);
        const int min_pts = static_cast<int>(min_points);
        if (!input.has_normals() && !input.has_colors() && !input.has_intensity())
            return from_pcl(*voxelize<pcl::PointXYZ>(to_pcl_xyz(input), leaf, min_pts));
        if (!input.has_intensity())
            return from_pcl(
                *voxelize<pcl::PointXYZRGBNormal>(to_pcl_rgb_normal(input), leaf, min_pts), input);
        Cloud out =
            from_pcl(*voxelize<pcl::PointXYZINormal>(to_pcl_i_normal(input), leaf, min_pts), input);
        if (input.has_colors()) {
            // No PCL point type holds colour and intensity: average the colours in a second pass.
            // Both passes see the same voxels in the same (voxel-index) order.
            const Cloud coloured = from_pcl(
                *voxelize<pcl::PointXYZRGBNormal>(to_pcl_rgb_normal(input), leaf, min_pts), input);
            if (coloured.size() != out.size())
                throw Error("voxel_grid_pcl: colour and intensity passes disagree");
            out.colors = coloured.colors;
        }
        return out;
    }
};

PCB_REGISTER_FILTER("voxel_grid_pcl", VoxelGridPcl, 1,
                    "PCL VoxelGrid: one point per occupied voxel, the centroid of its points",
                    param("leaf_m", 0.01, positive(), "voxel edge length", "m"),
                    param("min_points", 0, at_least(0),
                          "voxels with fewer points are dropped (0 and 1 keep all)", "points"));

}  // namespace
}  // namespace pcb
