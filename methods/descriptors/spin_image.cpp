// spin_image: PCL SpinImageEstimation (Johnson & Hebert, PAMI 1999), rectangular, not angular:
// (image_width + 1) x (2 image_width + 1) bilinearly interpolated bins of (alpha, beta), the
// distance from and along the normal axis, normalised to sum 1; dim 153 for image_width 8.
// Neighbours whose normal makes an angle with the keypoint's normal of cosine below
// support_angle_cos (in absolute value) are left out (0: none).
// @note Keypoint positions: PCL indexes its input normals with search-surface indices, so the
// input cloud must be the surface itself. Each keypoint is therefore described at the input point
// that stands for it (descriptor_common.hpp): its source point, or for source_index -1 the
// nearest surface point. Keypoints with fewer than min_neighbours surface points within
// radius_m (itself included) get a NaN row (PCL would throw). Single-threaded PCL class.
#include <pcl/features/spin_image.h>

#include <pcl/features/impl/spin_image.hpp>
#include <string>

#include "core/error.hpp"
#include "core/registry.hpp"
#include "methods/descriptors/descriptor_common.hpp"

namespace pcb {
namespace {

constexpr int kMaxWidth = 16;
using Image = pcl::Histogram<(kMaxWidth + 1) * (2 * kMaxWidth + 1)>;  // PCL fills the first dim

struct SpinImage final : Descriptor {
    double radius_m, support_angle_cos, normal_radius_m;
    int image_width, min_neighbours;
    explicit SpinImage(const Params& p)
        : radius_m(p.real("radius_m")),
          support_angle_cos(p.real("support_angle_cos")),
          normal_radius_m(p.real("normal_radius_m")),
          image_width(static_cast<int>(p.integer("image_width"))),
          min_neighbours(static_cast<int>(p.integer("min_neighbours"))) {}
    int dim() const { return (image_width + 1) * (2 * image_width + 1); }

    Features describe(const Cloud& cloud, const Keypoints& kp, Context& ctx) const override {
        check_describe_input("spin_image", cloud, kp);
        Features out = nan_features("spin_image", dim(), kp.size());
        if (kp.size() == 0) return out;
        const auto normals = unit_normals(cloud, normal_radius_m, ctx.threads);
        const Surface s = make_surface(cloud, &normals);
        const auto sidx = keypoint_surface_index(s, kp);
        std::vector<size_t> which;
        auto indices = std::make_shared<pcl::Indices>();
        for (size_t k = 0; k < kp.size(); ++k) {
            if (sidx[k] < 0) continue;
            const auto& q = (*s.xyz)[static_cast<size_t>(sidx[k])];
            if (count_within(s, Vec3f(q.x, q.y, q.z), radius_m) < min_neighbours) continue;
            which.push_back(k);
            indices->push_back(static_cast<pcl::index_t>(sidx[k]));
        }
        if (which.empty()) return out;

        pcl::SpinImageEstimation<pcl::PointXYZ, pcl::Normal, Image> est(
            static_cast<unsigned>(image_width), support_angle_cos, 0);
        est.setInputCloud(s.xyz);
        est.setIndices(indices);
        est.setInputNormals(s.normals);
        est.setSearchMethod(s.tree);
        est.setRadiusSearch(radius_m);
        pcl::PointCloud<Image> pc;
        est.compute(pc);
        if (pc.size() != which.size()) throw Error("spin_image: PCL SpinImageEstimation failed");
        copy_rows(
            pc, which, [](const Image& h) { return h.histogram; }, out);
        nan_incomplete_rows(out);  // every neighbour outside the support: 0 / 0
        return out;
    }
};

PCB_REGISTER_DESCRIPTOR(
    "spin_image", SpinImage, 1,
    "PCL SpinImageEstimation: (w+1) x (2w+1) spin image about the keypoint's normal",
    param("radius_m", 0.25, positive(), "support radius (the image's extent)", "m"),
    param("image_width", 8, in_range(1, kMaxWidth), "bins along alpha (w); dim = (w+1)(2w+1)",
          "bins"),
    param("support_angle_cos", 0.0, in_range(0.0, 1.0),
          "neighbours with |cos(normal angle)| below this are left out (0: none)"),
    param("min_neighbours", 2, at_least(2),
          "keypoints with fewer surface points within radius_m (itself included) get NaN",
          "points"),
    normal_radius_param());

}  // namespace
}  // namespace pcb
