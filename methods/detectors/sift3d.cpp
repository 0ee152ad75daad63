// sift3d: PCL 1.13 SIFTKeypoint<PointXYZI, PointWithScale> with depth as the intensity (papers/000:
// "3D implementation of SIFT differs from original in the use of depth as the intensity
// value"). Depth = distance of the point from the view's origin, ||p|| (a view's sensor sits at
// its origin), in metres. PCL (impl/sift_keypoint.hpp): per octave o the cloud of the previous
// octave is voxelised with leaf s_o = min_scale_m * 2^o (stop below 25 points); at scales
// s_o * 2^((i - 1) / S), i = 0..S + 2 (S = scales_per_octave), G_i = Gaussian-weighted mean depth
// within 3 sigma, DoG_i = G_{i+1} - G_i; a point is a keypoint at scale i (1..S) when its
// |DoG_i| >= min_contrast_m and it is the strict extremum of DoG_i over its 25 nearest points
// and of scales i - 1 and i + 1 there.
//
// Response: PCL outputs no response, so the detector runs PCL one octave at a time (same
// voxelisation chain, same keypoints) and recomputes |DoG_i| (m) at each keypoint on that
// octave's cloud with PCL's formula. Positions: PCL's are voxel centroids, not input points.
// snap_to_input (default): each keypoint moves to its nearest input point, which gives the
// source_index (so descriptors can be computed there); keypoints snapped to the same point keep
// the largest response; sorted by source index. Without it: PCL's positions, source_index -1,
// PCL's order (octave, then point). Single-threaded in PCL: threads do not matter.
#include <pcl/filters/voxel_grid.h>
#include <pcl/keypoints/sift_keypoint.h>
#include <pcl/search/kdtree.h>

#include <cmath>

#include "core/error.hpp"
#include "core/registry.hpp"
#include "methods/detectors/keypoint_util.hpp"

namespace pcb {
namespace {

using PointI = pcl::PointXYZI;
using CloudI = pcl::PointCloud<PointI>;

CloudI::Ptr depth_cloud(const Cloud& cloud) {
    auto pc = std::make_shared<CloudI>();
    pc->resize(cloud.size());
    for (size_t i = 0; i < cloud.size(); ++i) {
        const Vec3f& p = cloud.points[i];
        (*pc)[i].x = p.x(), (*pc)[i].y = p.y(), (*pc)[i].z = p.z();
        (*pc)[i].intensity = p.norm();
    }
    return pc;
}

// PCL's Gaussian filter response at point i for sigma (neighbours sorted by distance).
float gaussian_depth(const CloudI& cloud, const pcl::Indices& nn, const std::vector<float>& sq,
                     float sigma) {
    const float sigma_sq = sigma * sigma;
    float num = 0.f, den = 0.f;
    for (size_t j = 0; j < nn.size() && sq[j] <= 9 * sigma_sq; ++j) {
        const float w = std::exp(-0.5f * sq[j] / sigma_sq);
        num += cloud[static_cast<size_t>(nn[j])].intensity * w;
        den += w;
    }
    return num / den;
}

struct Sift3d final : Detector {
    static constexpr bool kSeedFree = true;  // no use of Context::seed
    double min_scale_m, min_contrast_m;
    int64_t octaves, scales_per_octave;
    bool snap_to_input;

    explicit Sift3d(const Params& p)
        : min_scale_m(p.real("min_scale_m")),
          min_contrast_m(p.real("min_contrast_m")),
          octaves(p.integer("octaves")),
          scales_per_octave(p.integer("scales_per_octave")),
          snap_to_input(p.boolean("snap_to_input")) {}

    // Keypoints of one octave with their |DoG| (PCL positions), appended to `out`. `cloud` is
    // `previous` voxelised at `base`, as PCL voxelises it internally (VoxelGrid is deterministic).
    void octave(const CloudI::Ptr& previous, const CloudI::Ptr& cloud, float base,
                Keypoints& out) const {
        const int S = static_cast<int>(scales_per_octave);
        pcl::SIFTKeypoint<PointI, pcl::PointWithScale> sift;
        sift.setInputCloud(previous);
        sift.setScales(base, 1, S);
        sift.setMinimumContrast(static_cast<float>(min_contrast_m));
        pcl::PointCloud<pcl::PointWithScale> found;
        sift.compute(found);
        if (found.empty()) return;
        pcl::search::KdTree<PointI> tree(true);
        tree.setInputCloud(cloud);
        std::vector<float> scales(static_cast<size_t>(S + 3));
        for (int i = 0; i <= S + 2; ++i)
            scales[static_cast<size_t>(i)] =
                base * powf(2.0f, (1.0f * static_cast<float>(i) - 1.0f) / static_cast<float>(S));
        pcl::Indices nn;
        std::vector<float> sq;
        for (const auto& k : found) {
            // The keypoint's scale (PCL reports one of scales[1..S]); the nearest, so that a
            // last-bit difference between PCL's pow and ours cannot run past the end (i + 1 <= S +
            // 2).
            size_t i = 1;
            for (size_t j = 2; j + 1 < scales.size(); ++j)
                if (std::abs(scales[j] - k.scale) < std::abs(scales[i] - k.scale)) i = j;
            if (tree.nearestKSearch(PointI(k.x, k.y, k.z, 0.f), 1, nn, sq) != 1)
                throw Error("sift3d: keypoint not found in its octave");
            const auto at = static_cast<pcl::index_t>(nn[0]);
            tree.radiusSearch(at, 3.0 * scales[i + 1], nn, sq);
            const float dog = gaussian_depth(*cloud, nn, sq, scales[i + 1]) -
                              gaussian_depth(*cloud, nn, sq, scales[i]);
            out.points.emplace_back(k.x, k.y, k.z);
            out.source_index.push_back(-1);
            out.response.push_back(std::abs(dog));
        }
    }

    Keypoints detect(const Cloud& input, Context&) const override {
        const keypoints::FinitePart part = keypoints::finite_part(input, "sift3d");
        CloudI::Ptr cloud = depth_cloud(part.cloud);
        Keypoints found;
        float base = static_cast<float>(min_scale_m);
        for (int64_t o = 0; o < octaves; ++o, base *= 2) {
            pcl::VoxelGrid<PointI> grid;  // PCL's chain: each octave voxelises the previous one
            grid.setLeafSize(base, base, base);
            grid.setInputCloud(cloud);
            auto next = std::make_shared<CloudI>();
            grid.filter(*next);
            if (next->size() < 25) break;  // PCL stops there too
            octave(cloud, next, base, found);
            cloud = next;
        }
        if (!snap_to_input) return found;
        pcl::search::KdTree<PointI> tree(true);
        tree.setInputCloud(depth_cloud(part.cloud));
        pcl::Indices nn;
        std::vector<float> sq;
        std::vector<int64_t> indices;
        for (const auto& p : found.points) {
            tree.nearestKSearch(PointI(p.x(), p.y(), p.z(), 0.f), 1, nn, sq);
            indices.push_back(part.source[static_cast<size_t>(nn[0])]);
        }
        return keypoints::keypoints_at(input, indices, found.response);
    }
};

PCB_REGISTER_DETECTOR(
    "sift3d", Sift3d, 1,
    "PCL SIFTKeypoint, depth (distance from the view origin) as intensity; response = |DoG|",
    param("min_scale_m", 0.01, positive(),
          "standard deviation of the smallest scale (also the first octave's voxel leaf)", "m"),
    param("octaves", 6, at_least(1), "octaves (each doubles the scale and the voxel leaf)"),
    param("scales_per_octave", 4, at_least(1), "scales computed per octave"),
    param("min_contrast_m", 0.001, at_least(0.0),
          "smallest |difference of Gaussians| of depth kept as a keypoint", "m"),
    param("snap_to_input", true,
          "move each keypoint to its nearest input point and report that point's index"));

}  // namespace
}  // namespace pcb
