// shot_pcl and shot_color_pcl: PCL SHOTEstimationOMP (Tombari et al., ECCV 2010; 352 values: 32
// spatial sectors x 11 cosine bins) and SHOTColorEstimationOMP (Tombari et al., ICIP 2011; 1344
// values: the 352 shape values then 32 x 31 CIELab colour bins). Described at the keypoint
// positions over the search surface (descriptor_common.hpp). The local reference frame is PCL's
// SHOT LRF (SHOTLocalReferenceFrameEstimationOMP, radius lrf_radius_m, deterministic: no random
// sign disambiguation), computed first so that keypoints whose frame is undefined (fewer than 5
// surface neighbours) get a NaN row without PCL's per-point warning. Each keypoint is
// computed independently: the result does not depend on threads. The peers of our kernel
// (`shot`, `shot_color`: kernels/shot), which follows this definition.
#include <pcl/common/io.h>
#include <pcl/features/shot_lrf_omp.h>
#include <pcl/features/shot_omp.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "core/error.hpp"
#include "core/registry.hpp"
#include "methods/descriptors/descriptor_common.hpp"
#include "methods/descriptors/shot_params.hpp"

namespace pcb {
namespace {

using Frames = pcl::PointCloud<pcl::ReferenceFrame>;

struct ShotConfig {
    double radius_m, lrf_radius_m, normal_radius_m;
    explicit ShotConfig(const Params& p)
        : radius_m(p.real("radius_m")),
          lrf_radius_m(p.real("lrf_radius_m") > 0.0 ? p.real("lrf_radius_m") : radius_m),
          normal_radius_m(p.real("normal_radius_m")) {}
};

bool frame_ok(const pcl::ReferenceFrame& f) {
    return std::isfinite(f.x_axis[0]) && std::isfinite(f.y_axis[0]) && std::isfinite(f.z_axis[0]);
}

/// Frames of the keypoints `which`, and `which` narrowed to those with a defined frame.
template <class P>
Frames::Ptr keypoint_frames(const typename pcl::PointCloud<P>::Ptr& surface,
                            const pcl::PointCloud<pcl::PointXYZ>::Ptr& kp_xyz, double lrf_radius_m,
                            int threads, std::vector<size_t>& which) {
    typename pcl::PointCloud<P>::Ptr kp_p(new pcl::PointCloud<P>);
    pcl::copyPointCloud(*kp_xyz, *kp_p);
    pcl::SHOTLocalReferenceFrameEstimationOMP<P, pcl::ReferenceFrame> lrf;
    lrf.setNumberOfThreads(static_cast<unsigned>(std::max(1, threads)));
    lrf.setInputCloud(kp_p);
    lrf.setSearchSurface(surface);
    lrf.setRadiusSearch(lrf_radius_m);
    Frames all;
    lrf.compute(all);
    auto kept = std::make_shared<Frames>();
    std::vector<size_t> kept_which;
    for (size_t j = 0; j < all.size() && j < which.size(); ++j)
        if (frame_ok(all[j])) {
            kept->push_back(all[j]);
            kept_which.push_back(which[j]);
        }
    which = std::move(kept_which);
    return kept;
}

/// Runs SHOT estimator `est` (shape or colour) on the keypoints `which` (input cloud `kp_cloud`
/// in keypoint order) and copies its rows into `out`.
template <class Est, class P, class Out>
void run_shot(Est& est, const ShotConfig& c, const typename pcl::PointCloud<P>::Ptr& surface,
              const Surface& s, const typename pcl::PointCloud<P>::Ptr& kp_cloud,
              const Frames::Ptr& frames, const std::vector<size_t>& which, int threads,
              Features& out) {
    est.setNumberOfThreads(static_cast<unsigned>(std::max(1, threads)));
    est.setInputCloud(kp_cloud);
    est.setSearchSurface(surface);
    est.setInputNormals(s.normals);
    est.setInputReferenceFrames(frames);
    est.setRadiusSearch(c.radius_m);
    pcl::PointCloud<Out> pc;
    est.compute(pc);
    if (pc.size() != which.size()) throw Error(out.descriptor + ": PCL SHOT estimation failed");
    copy_rows(
        pc, which, [](const Out& o) { return o.descriptor; }, out);
    nan_incomplete_rows(out);
}

struct Shot final : Descriptor {
    ShotConfig c;
    explicit Shot(const Params& p) : c(p) {}

    Features describe(const Cloud& cloud, const Keypoints& kp, Context& ctx) const override {
        check_describe_input("shot_pcl", cloud, kp);
        Features out = nan_features("shot_pcl", 352, kp.size());
        if (kp.size() == 0) return out;
        const auto normals = unit_normals(cloud, c.normal_radius_m, ctx.threads);
        const Surface s = make_surface(cloud, &normals);
        auto which = described_keypoints(keypoint_surface_index(s, kp));
        if (which.empty()) return out;
        const auto frames = keypoint_frames<pcl::PointXYZ>(s.xyz, keypoint_cloud(kp, which),
                                                           c.lrf_radius_m, ctx.threads, which);
        if (which.empty()) return out;
        pcl::SHOTEstimationOMP<pcl::PointXYZ, pcl::Normal, pcl::SHOT352> est;
        run_shot<decltype(est), pcl::PointXYZ, pcl::SHOT352>(
            est, c, s.xyz, s, keypoint_cloud(kp, which), frames, which, ctx.threads, out);
        return out;
    }
};

using Rgba = pcl::PointXYZRGBA;

pcl::PointCloud<Rgba>::Ptr coloured(const pcl::PointCloud<pcl::PointXYZ>& xyz,
                                    const std::vector<Rgb8>& colours) {
    auto pc = std::make_shared<pcl::PointCloud<Rgba>>();
    for (size_t i = 0; i < xyz.size(); ++i) {
        Rgba p;
        p.x = xyz[i].x, p.y = xyz[i].y, p.z = xyz[i].z;
        p.r = colours[i].r, p.g = colours[i].g, p.b = colours[i].b, p.a = 255;
        pc->push_back(p);
    }
    return pc;
}

struct ShotColor final : Descriptor {
    ShotConfig c;
    explicit ShotColor(const Params& p) : c(p) {}

    Features describe(const Cloud& cloud, const Keypoints& kp, Context& ctx) const override {
        check_describe_input("shot_color_pcl", cloud, kp);
        if (!cloud.has_colors())
            throw Error(
                "shot_color_pcl: the cloud has no colours; SHOTRGB needs per-point RGB (use "
                "shot_pcl for uncoloured clouds)");
        Features out = nan_features("shot_color_pcl", 1344, kp.size());
        if (kp.size() == 0) return out;
        const auto normals = unit_normals(cloud, c.normal_radius_m, ctx.threads);
        const Surface s = make_surface(cloud, &normals);
        const auto sidx = keypoint_surface_index(s, kp);
        std::vector<Rgb8> surface_colours(s.size());
        for (size_t i = 0; i < cloud.size(); ++i)
            if (s.of_input[i] >= 0) surface_colours[s.of_input[i]] = cloud.colors[i];
        const auto surface = coloured(*s.xyz, surface_colours);
        auto which = described_keypoints(sidx);
        if (which.empty()) return out;
        const auto frames = keypoint_frames<Rgba>(surface, keypoint_cloud(kp, which),
                                                  c.lrf_radius_m, ctx.threads, which);
        if (which.empty()) return out;
        // The keypoint's own colour (the centre of SHOTRGB's colour differences): its source
        // point's, or the nearest surface point's for source_index -1.
        std::vector<Rgb8> kp_colours;
        for (const size_t k : which) kp_colours.push_back(surface_colours[sidx[k]]);
        pcl::SHOTColorEstimationOMP<Rgba, pcl::Normal, pcl::SHOT1344> est;
        run_shot<decltype(est), Rgba, pcl::SHOT1344>(
            est, c, surface, s, coloured(*keypoint_cloud(kp, which), kp_colours), frames, which,
            ctx.threads, out);
        return out;
    }
};

PCB_REGISTER_DESCRIPTOR("shot_pcl", Shot, 1,
                        "PCL SHOTEstimationOMP: 352-value Signature of Histograms of OrienTations "
                        "(the peer of our `shot`)",
                        shot_params());
PCB_REGISTER_DESCRIPTOR("shot_color_pcl", ShotColor, 1,
                        "PCL SHOTColorEstimationOMP: 1344-value SHOT with CIELab colour "
                        "histograms; needs a coloured cloud (the peer of our `shot_color`)",
                        shot_params());

}  // namespace
}  // namespace pcb
