// voxel_grid_open3d: Open3D 0.16's PointCloud::VoxelDownSample. Its cells are not PCL's: they
// start at the cloud's own minimum bound less half a leaf, cell = floor((p - (min - leaf/2)) /
// leaf) in double, so the occupied voxels and centroids differ from voxel_grid /
// voxel_grid_pcl (world-aligned cells). Each output point is the mean (in double) of its cell's
// positions, normals (averaged, not renormalised) and colours (rounded back to 8 bits); Open3D
// has no intensity slot, so intensity is the mean over the same points, taken from
// VoxelDownSampleAndTrace's per-voxel index lists (same cells and order). No min_points (Open3D
// has none). Output order is Open3D's hash-map iteration order: deterministic for a given
// standard library, not sorted. Non-finite points are removed first (Open3D would let them
// poison the bounds). Open3D's "voxel_size is too small" is raised as pcb::Error.
#include <cmath>
#include <stdexcept>

#include "core/convert_open3d.hpp"
#include "core/error.hpp"
#include "core/registry.hpp"

namespace pcb {
namespace {

bool finite(const Vec3f& p) {
    return std::isfinite(p.x()) && std::isfinite(p.y()) && std::isfinite(p.z());
}

// Mean intensity of each output voxel, from the trace's index lists.
std::vector<float> mean_intensity(const std::vector<std::vector<int>>& members,
                                  const std::vector<float>& intensity) {
    std::vector<float> out;
    out.reserve(members.size());
    for (const auto& m : members) {
        double sum = 0.0;
        for (int i : m) sum += intensity[static_cast<size_t>(i)];
        out.push_back(static_cast<float>(sum / static_cast<double>(m.size())));
    }
    return out;
}

Cloud downsample(const Cloud& in, double leaf_m) {
    const open3d::geometry::PointCloud pc = to_open3d(in);
    if (!in.has_intensity()) return from_open3d(*pc.VoxelDownSample(leaf_m), in);
    // VoxelDownSample's own bounds, so the trace sees the same cells in the same order.
    const Eigen::Vector3d half = Eigen::Vector3d::Constant(leaf_m) * 0.5;
    const auto [down, cubic, members] =
        pc.VoxelDownSampleAndTrace(leaf_m, pc.GetMinBound() - half, pc.GetMaxBound() + half, false);
    (void)cubic;
    Cloud out = from_open3d(*down, in);
    out.intensity = mean_intensity(members, in.intensity);
    return out;
}

struct VoxelGridOpen3d final : CloudStage {
    double leaf_m;
    explicit VoxelGridOpen3d(const Params& p) : leaf_m(p.real("leaf_m")) {}

    Cloud apply(const Cloud& input, Context&) const override {
        if (input.empty()) throw Error("voxel_grid_open3d: empty input cloud");
        Cloud finite_part;
        bool all_finite = true;
        for (const auto& p : input.points) all_finite = all_finite && finite(p);
        if (!all_finite) {
            finite_part = input.empty_like(input.size());
            for (size_t i = 0; i < input.size(); ++i)
                if (finite(input.points[i])) finite_part.push_from(input, i);
            if (finite_part.empty())
                throw Error("voxel_grid_open3d: the cloud has no finite point");
        }
        try {
            return downsample(all_finite ? input : finite_part, leaf_m);
        } catch (const Error&) {
            throw;
        } catch (const std::runtime_error& e) {  // Open3D's LogError
            throw Error(std::string("voxel_grid_open3d: Open3D failed (") + e.what() +
                        "); use a larger leaf_m");
        }
    }
};

PCB_REGISTER_FILTER("voxel_grid_open3d", VoxelGridOpen3d, 1,
                    "Open3D VoxelDownSample: cells from the cloud's min bound - leaf/2, means",
                    param("leaf_m", 0.01, positive(), "voxel edge length", "m"));

}  // namespace
}  // namespace pcb
