// mls_smooth_pcl: PCL 1.13's MovingLeastSquares as a smoother: upsampling NONE, so each input
// point is projected onto the polynomial fitted to its neighbours within search_radius_m
// (Gaussian weights, PCL's default sqr_gauss_param = radius^2). PCL drops the points with fewer
// than 3 neighbours (themselves included) in the radius; so does this, and counts them in
// ctx.counts["dropped"]. Colours and intensity come from each output point's source point
// (getCorrespondingIndices). Normals, when the input has them: the MLS surface normal
// (compute_normals = true), flipped to agree with the source point's normal since PCL's sign is
// arbitrary, or the source point's normal (false); a cloud without normals gets none (filters
// keep the input's fields). PCL runs its OpenMP loop on ctx.threads threads and concatenates the
// threads' outputs, so its order depends on the thread count; each point's result does not, and
// the output is put in input order, which makes it identical for any thread count.
// Non-finite points are excluded from the fit and the output.
#include <pcl/search/kdtree.h>
#include <pcl/surface/mls.h>

#include <algorithm>
#include <cmath>
#include <numeric>

#include "core/convert_pcl.hpp"
#include "core/error.hpp"
#include "core/registry.hpp"

namespace pcb {
namespace {

using Mls = pcl::MovingLeastSquares<pcl::PointXYZ, pcl::PointNormal>;

pcl::MLSResult::ProjectionMethod projection_of(const std::string& name) {
    if (name == "none") return pcl::MLSResult::NONE;
    return name == "orthogonal" ? pcl::MLSResult::ORTHOGONAL : pcl::MLSResult::SIMPLE;
}

// Input indices of the finite points, or null when every point is finite.
pcl::IndicesPtr pcl_finite_indices(const Cloud& in) {
    const std::vector<size_t> finite = pcb::finite_indices(in);
    if (finite.size() == in.size()) return nullptr;
    return std::make_shared<pcl::Indices>(finite.begin(), finite.end());
}

struct MlsSmoothPcl final : CloudStage {
    double radius_m;
    int order;
    bool compute_normals;
    pcl::MLSResult::ProjectionMethod projection;
    explicit MlsSmoothPcl(const Params& p)
        : radius_m(p.real("search_radius_m")),
          order(static_cast<int>(p.integer("polynomial_order"))),
          compute_normals(p.boolean("compute_normals")),
          projection(projection_of(p.str("projection"))) {}

    // PCL's output points with the input index of each, sorted by that index.
    std::pair<pcl::PointCloud<pcl::PointNormal>, std::vector<size_t>> run(const Cloud& in,
                                                                          int threads) const {
        auto pc = to_pcl_xyz(in);
        pc->is_dense = false;
        Mls mls;
        mls.setInputCloud(pc);
        if (auto idx = pcl_finite_indices(in)) mls.setIndices(idx);
        mls.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>(false));
        mls.setSearchRadius(radius_m);
        mls.setPolynomialOrder(order);
        mls.setProjectionMethod(projection);
        mls.setUpsamplingMethod(Mls::NONE);
        mls.setComputeNormals(compute_normals && in.has_normals());
        mls.setNumberOfThreads(static_cast<unsigned>(std::max(1, threads)));
        pcl::PointCloud<pcl::PointNormal> out;
        mls.process(out);
        const auto& source = mls.getCorrespondingIndices()->indices;
        if (source.size() != out.size()) throw Error("mls_smooth_pcl: PCL lost its index map");
        std::vector<size_t> order_of(out.size());
        std::iota(order_of.begin(), order_of.end(), size_t{0});
        std::sort(order_of.begin(), order_of.end(),
                  [&](size_t a, size_t b) { return source[a] < source[b]; });
        pcl::PointCloud<pcl::PointNormal> sorted;
        std::vector<size_t> src;
        for (size_t j : order_of) sorted.push_back(out[j]), src.push_back(source[j]);
        return {std::move(sorted), std::move(src)};
    }

    Cloud apply(const Cloud& input, Context& ctx) const override {
        if (input.empty()) throw Error("mls_smooth_pcl: empty input cloud");
        const auto [pc, src] = run(input, ctx.threads);
        Cloud out;
        for (size_t j = 0; j < pc.size(); ++j) {
            out.push_from(input, src[j]);
            out.points.back() = Vec3f(pc[j].x, pc[j].y, pc[j].z);
            if (!input.has_normals() || !compute_normals) continue;
            const Vec3f n(pc[j].normal_x, pc[j].normal_y, pc[j].normal_z);
            out.normals.back() = n.dot(input.normals[src[j]]) < 0.f ? Vec3f(-n) : n;
        }
        ctx.counts["dropped"] = static_cast<double>(input.size() - out.size());
        return out;
    }
};

PCB_REGISTER_FILTER(
    "mls_smooth_pcl", MlsSmoothPcl, 1,
    "PCL MovingLeastSquares projection (no upsampling): smoothed input points, PCL's drops",
    param("search_radius_m", 0.03, positive(), "neighbourhood radius of each fit", "m"),
    param("polynomial_order", 2, in_range(1, 5), "order of the fitted polynomial (1 = plane)"),
    param("compute_normals", true,
          "input with normals: output the MLS surface normal (else the input point's)"),
    param("projection", "simple", one_of({"simple", "orthogonal", "none"}),
          "PCL's projection onto the fit: along the plane normal, closest point, or plane"));

}  // namespace
}  // namespace pcb
