// shot and shot_color: our SHOT kernel (kernels/shot/shot_kernel.hpp), PCL 1.13's definition of
// SHOTEstimationOMP (352 values: 32 volumes x 11 cosine values) and SHOTColorEstimationOMP (1344:
// then 32 x 31 CIELab colour values), with PCL's SHOT local reference frame (radius lrf_radius_m),
// described at the keypoint positions over the search surface (descriptor_common.hpp's
// conventions: the finite input points with a defined normal). A keypoint's colour (SHOTRGB's
// reference) is its source point's, or the nearest surface point's for source_index -1. PCL's own
// are `shot_pcl` and `shot_color_pcl`, the peers; the rows agree to float rounding
// (tests/test_shot_kernel.cpp, benchmarks/bench_shot.cpp).
//
// Surfaces are shared: the grid, normals and CIELab colours of one surface (the same points,
// normals and colours, bit for bit) at one radius are kept in a process-wide memo, so the runs
// that describe one view (every detector's keypoints) build them once. The result is the same
// with or without the memo, and does not depend on threads.
#include <memory>
#include <string>

#include "core/error.hpp"
#include "core/knn.hpp"
#include "core/memo.hpp"
#include "core/registry.hpp"
#include "kernels/shot/shot_kernel.hpp"
#include "methods/common/surface_key.hpp"
#include "methods/descriptors/describe_util.hpp"
#include "methods/descriptors/shot_params.hpp"

namespace pcb {
namespace {

Memo<std::string, shot::Surface>& surfaces() {
    static Memo<std::string, shot::Surface> memo(6);  // two views x (frame, histogram) radii
    return memo;
}

std::string colour_key(const std::vector<Rgb8>* colours) {
    if (!colours) return "-";
    uint64_t h = 0xcbf29ce484222325ull;
    for (const Rgb8& c : *colours)
        for (const uint8_t v : {c.r, c.g, c.b}) h = (h ^ v) * 0x100000001b3ull;
    return std::to_string(h);
}

Features describe_shot(const std::string& method, const Params& p, const Cloud& cloud,
                       const Keypoints& kp, Context& ctx, bool colour) {
    check_describe_input(method, cloud, kp);
    if (colour && !cloud.has_colors())
        throw Error(method +
                    ": the cloud has no colours; SHOTRGB needs per-point RGB (use shot for "
                    "uncoloured clouds)");
    const int dim = colour ? shot::kColourDim : shot::kShapeDim;
    Features out = nan_features(method, dim, kp.size());
    if (kp.size() == 0) return out;
    const double radius = p.real("radius_m");
    const double lrf_radius = p.real("lrf_radius_m") > 0.0 ? p.real("lrf_radius_m") : radius;
    const auto normals = unit_normals(cloud, p.real("normal_radius_m"), ctx.threads);
    const std::vector<int64_t> of_input = surface_indices(cloud, &normals);
    std::vector<Vec3f> pts, nrm;
    std::vector<Rgb8> rgb;
    for (size_t i = 0; i < cloud.size(); ++i) {
        if (of_input[i] < 0) continue;
        pts.push_back(cloud.points[i]), nrm.push_back(normals[i]);
        if (colour) rgb.push_back(cloud.colors[i]);
    }
    if (pts.empty()) return out;
    // Keypoints described: a finite position whose source point (or, for source_index -1, the
    // nearest surface point) is on the surface; its colour is that point's.
    std::vector<size_t> which;
    std::vector<Vec3f> queries;
    std::vector<Rgb8> query_rgb;
    std::unique_ptr<KdTree> tree;
    for (size_t k = 0; k < kp.size(); ++k) {
        if (!is_finite(kp.points[k])) continue;
        int64_t s = kp.source_index[k];
        if (s >= 0) {
            s = of_input[static_cast<size_t>(s)];
            if (s < 0) continue;
        } else if (colour) {
            if (!tree) tree = std::make_unique<KdTree>(pts);
            s = static_cast<int64_t>(tree->nearest(kp.points[k]));
        }
        which.push_back(k);
        queries.push_back(kp.points[k]);
        if (colour) query_rgb.push_back(rgb[static_cast<size_t>(s)]);
    }
    if (which.empty()) return out;
    const std::vector<Rgb8>* colours = colour ? &rgb : nullptr;
    auto surface_at = [&](double r) {
        return surfaces().get(surface_key(pts, nrm, r) + ":" + colour_key(colours),
                              [&] { return shot::make_surface(pts, nrm, colours, r); });
    };
    const auto surface = surface_at(radius);
    const auto lrf = lrf_radius == radius ? surface : surface_at(lrf_radius);
    const std::vector<float> rows =
        shot::describe(*lrf, *surface, queries, colour ? &query_rgb : nullptr, ctx.threads);
    for (size_t j = 0; j < which.size(); ++j)
        std::copy(rows.begin() + static_cast<std::ptrdiff_t>(j * dim),
                  rows.begin() + static_cast<std::ptrdiff_t>((j + 1) * dim),
                  out.data.begin() + static_cast<std::ptrdiff_t>(which[j] * dim));
    nan_incomplete_rows(out);
    return out;
}

struct Shot final : Descriptor {
    Params p;
    explicit Shot(const Params& params) : p(params) {}
    Features describe(const Cloud& cloud, const Keypoints& kp, Context& ctx) const override {
        return describe_shot("shot", p, cloud, kp, ctx, false);
    }
};

struct ShotColor final : Descriptor {
    Params p;
    explicit ShotColor(const Params& params) : p(params) {}
    Features describe(const Cloud& cloud, const Keypoints& kp, Context& ctx) const override {
        return describe_shot("shot_color", p, cloud, kp, ctx, true);
    }
};

PCB_REGISTER_DESCRIPTOR("shot", Shot, 2,
                        "our SHOT kernel (PCL's SHOTEstimationOMP definition, surfaces shared "
                        "between runs on one view): 352-value Signature of Histograms of "
                        "OrienTations",
                        shot_params());
PCB_REGISTER_DESCRIPTOR("shot_color", ShotColor, 2,
                        "our SHOT kernel with PCL's SHOTColorEstimationOMP definition: 1344-value "
                        "SHOT with CIELab colour histograms; needs a coloured cloud",
                        shot_params());

}  // namespace
}  // namespace pcb
