// Plumbing shared by the descriptor adapters (fpfh, fpfh_open3d, shot, shot_color, usc,
// spin_image): input checks, unit normals, the search surface, the keypoint -> surface mapping
// and the copy of PCL histograms into Features rows. Include only from adapter .cpp files (PCL).
//
// Conventions every adapter follows:
// - Features has exactly one row per keypoint, in keypoint order; undefined rows are NaN.
// - The search surface is the input cloud without its non-finite points and, for descriptors
//   that use normals, without the points whose normal is undefined (NaN: fewer than 3
//   neighbours within normal_radius_m). PCL would otherwise bin NaN angles into bin 0.
// - A keypoint's own normal is the normal of its source point; a keypoint with source_index -1
//   takes the normal of the nearest surface point. A keypoint whose normal is undefined gets a NaN
//   row from every normal-using descriptor (docs/design.md: "no neighbours, no normal").
#pragma once

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "core/params.hpp"
#include "core/types.hpp"
#include "methods/descriptors/describe_util.hpp"

namespace pcb {

/// The search surface (see the conventions above).
struct Surface {
    pcl::PointCloud<pcl::PointXYZ>::Ptr xyz;
    pcl::PointCloud<pcl::Normal>::Ptr normals;  // null when built without normals
    std::vector<int64_t> of_input;              // surface index of each input point, or -1
    pcl::search::KdTree<pcl::PointXYZ>::Ptr tree;
    size_t size() const { return xyz->size(); }
};

/// `normals` null: every finite input point (no normals attached).
Surface make_surface(const Cloud& cloud, const std::vector<Vec3f>* normals);

/// Surface index standing for each keypoint: its source point's, or for source_index -1 the
/// nearest surface point's. -1 when the keypoint's position is not finite, its source point is
/// not on the surface (undefined normal) or the surface is empty.
std::vector<int64_t> keypoint_surface_index(const Surface& surface, const Keypoints& kp);

/// Number of surface points within radius_m of `p` (the point itself included, as in PCL).
int count_within(const Surface& surface, const Vec3f& p, double radius_m);

/// The positions of the keypoints listed in `which` (the PCL input cloud of a describer).
pcl::PointCloud<pcl::PointXYZ>::Ptr keypoint_cloud(const Keypoints& kp,
                                                   const std::vector<size_t>& which);

/// Keypoints a normal-using PCL describer computes (surface index >= 0), in keypoint order.
std::vector<size_t> described_keypoints(const std::vector<int64_t>& surface_index);

/// Copies the first `out.dim` values of `field(pc[j])` into row `which[j]` of `out`.
template <class PointOut, class Field>
void copy_rows(const pcl::PointCloud<PointOut>& pc, const std::vector<size_t>& which, Field field,
               Features& out) {
    const auto dim = static_cast<size_t>(out.dim);
    for (size_t j = 0; j < which.size() && j < pc.size(); ++j) {
        const float* src = field(pc[j]);
        float* dst = out.data.data() + which[j] * dim;
        for (size_t d = 0; d < dim; ++d) dst[d] = src[d];
    }
}

}  // namespace pcb
