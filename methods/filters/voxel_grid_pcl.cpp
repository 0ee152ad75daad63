// voxel_grid_pcl: PCL's VoxelGrid (centroid of the points in each voxel; normals, colours and
// intensity averaged too). Output order is PCL's (sorted by voxel index), deterministic.
#include <pcl/filters/voxel_grid.h>

#include <cmath>
#include <cstdint>
#include <limits>

#include "core/convert_pcl.hpp"
#include "core/error.hpp"
#include "core/registry.hpp"

namespace pcb {
namespace {

// PCL silently returns the input unchanged when the voxel count overflows int32; refuse instead.
void check_voxel_count(const Cloud& input, double leaf_m) {
    Eigen::Vector3f lo = input.points[0], hi = input.points[0];
    for (const auto& p : input.points) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
    double count = 1.0;
    for (int d = 0; d < 3; ++d) count *= std::floor((hi[d] - lo[d]) / leaf_m) + 1.0;
    if (count > static_cast<double>(std::numeric_limits<int32_t>::max()))
        throw Error("voxel_grid_pcl: leaf_m = " + std::to_string(leaf_m) +
                    " gives more voxels than PCL's int32 index allows for this cloud's extent; "
                    "use a larger leaf_m");
}

template <class P>
typename pcl::PointCloud<P>::Ptr voxelize(const typename pcl::PointCloud<P>::Ptr& in, float leaf,
                                          int min_points) {
    pcl::VoxelGrid<P> grid;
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
        if (input.empty()) return input;
        check_voxel_count(input, leaf_m);
        const auto leaf = static_cast<float>(leaf_m);
        const int min_pts = static_cast<int>(min_points);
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
