// mls_upsample_pcl: PCL 1.13's MovingLeastSquares with one of its three upsampling methods, then
// the output-size protocol of upsample_util.hpp (exactly round(ratio * N) points: FPS down, or
// fewer counted as points_short).
//
// Every input point first gets PCL's MLS fit: the points within search_radius_m (Gaussian
// weights, sqr_gauss_param = radius^2), a plane, then a polynomial of polynomial_order; points
// with fewer than 3 neighbours (themselves included) get no fit and make nothing, as in PCL.
// - sample_local_plane (PCL as is): each fitted point makes the grid points (u, v) =
//   (-R + i*step, -R + j*step) with u^2 + v^2 < R^2 on its local plane (R =
//   upsampling_radius_m, PCL's float loop), each projected onto its polynomial.
// - random_uniform_density: PCL's rule — a point with n neighbours makes floor(D / 2 / n) random
//   points (D = point_density), (u, v) uniform in the disc of radius search_radius_m / 2 on its
//   plane, projected onto the polynomial when order > 1 and n >= 5 * coefficients (else onto the
//   plane); a point with floor(D / 2 / n) = 0 makes its own projection. PCL draws them from a
//   generator seeded by std::random_device (no two runs alike) and shared by its threads, so
//   this adapter runs PCL for the fits only (upsampling NONE, cached results) and draws the
//   points itself on PCL's MLSResult, with one generator per input point seeded from
//   ctx.seed and the point's index: the same seed gives the same cloud on any thread count.
// - voxel_grid_dilation (PCL as is): voxels of dilation_voxel_size_m holding an input point,
//   dilated dilation_iterations times (26-neighbourhood); each voxel centre is projected onto
//   the fit of its nearest input point.
// Automatic sizes (parameter 0): from the mean nearest-neighbour spacing s of the input —
// search_radius_m = 7 s (about 38 neighbours on a uniformly random surface sample: PCL projects
// random and voxel points onto the polynomial only with at least 5 x its coefficients, 30 for
// order 2, and onto the plane below that); upsampling_radius_m = 2 s; upsampling_step_m = R / m
// with the smallest m whose grid has at least 2 * ratio points; point_density = 2 * ceil(2 * ratio)
// * the median neighbour count; dilation_voxel_size_m = s / 2. The values used are in the record's
// counts. Output fields: the input's. Normals (input with normals only): the MLS surface normal,
// turned to agree with the source point's normal (PCL's sign is arbitrary); colours and intensity:
// the source point's (the point whose fit made it). Output order before FPS: by source point, then
// PCL's order within it, so 1 and 4 threads agree. Non-finite input points are ignored.
#include <pcl/search/kdtree.h>
#include <pcl/surface/mls.h>

#include <algorithm>
#include <cmath>
#include <numeric>

#include "core/convert_pcl.hpp"
#include "core/error.hpp"
#include "core/random.hpp"
#include "core/registry.hpp"
#include "methods/upsamplers/upsample_util.hpp"

namespace pcb {
namespace {

using Mls = pcl::MovingLeastSquares<pcl::PointXYZ, pcl::PointNormal>;
enum class Method { plane, density, dilation };

// Grid points PCL's SAMPLE_LOCAL_PLANE loop makes per input point (same float arithmetic).
size_t plane_grid_count(double radius, double step) {
    size_t n = 0;
    for (float u = -static_cast<float>(radius); u <= radius; u += static_cast<float>(step))
        for (float v = -static_cast<float>(radius); v <= radius; v += static_cast<float>(step))
            if (u * u + v * v < radius * radius) ++n;
    return n;
}

struct Made {  // what PCL (or our draw) made, with the input index of each point's source
    std::vector<Vec3f> points, normals;
    std::vector<size_t> source;
};

struct MlsUpsamplePcl final : CloudStage {
    Method method;
    double ratio, search_radius, up_radius, up_step, voxel;
    int order, density, iterations;

    explicit MlsUpsamplePcl(const Params& p)
        : method(p.str("method") == "sample_local_plane"       ? Method::plane
                 : p.str("method") == "random_uniform_density" ? Method::density
                                                               : Method::dilation),
          ratio(p.real("ratio")),
          search_radius(p.real("search_radius_m")),
          up_radius(p.real("upsampling_radius_m")),
          up_step(p.real("upsampling_step_m")),
          voxel(p.real("dilation_voxel_size_m")),
          order(static_cast<int>(p.integer("polynomial_order"))),
          density(static_cast<int>(p.integer("point_density"))),
          iterations(static_cast<int>(p.integer("dilation_iterations"))) {}

    Cloud apply(const Cloud& input, Context& ctx) const override {
        if (input.empty()) throw Error("mls_upsample_pcl: empty input cloud");
        std::vector<size_t> index;
        const Cloud in = finite_points(input, &index);
        if (in.size() < 3) throw Error("mls_upsample_pcl: fewer than 3 finite input points");
        const size_t target = upsample_target(in, ratio);
        const int threads = std::max(1, ctx.threads);
        const double s = mean_nn_spacing(in.points, threads);
        if (!(s > 0.0)) throw Error("mls_upsample_pcl: every input point is at one position");
        const double r = search_radius > 0.0 ? search_radius : 7.0 * s;
        ctx.counts["search_radius_m"] = r;

        Mls mls;
        mls.setInputCloud(to_pcl_xyz(in));
        mls.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>(false));
        mls.setSearchRadius(r);
        mls.setPolynomialOrder(order);
        mls.setComputeNormals(true);
        mls.setNumberOfThreads(static_cast<unsigned>(threads));
        if (method == Method::plane) {
            const double R = up_radius > 0.0 ? up_radius : 2.0 * s;
            double step = up_step;
            for (int m = 1; step <= 0.0; ++m)
                if (m == 64 || plane_grid_count(R, R / m) >= 2.0 * ratio) step = R / m;
            if (plane_grid_count(R, step) > 100000)
                throw Error("mls_upsample_pcl: upsampling_step_m " + std::to_string(step) +
                            " makes more than 100000 points per input point; use a larger step");
            ctx.counts["upsampling_radius_m"] = R, ctx.counts["upsampling_step_m"] = step;
            mls.setUpsamplingMethod(Mls::SAMPLE_LOCAL_PLANE);
            mls.setUpsamplingRadius(R);
            mls.setUpsamplingStepSize(step);
        } else if (method == Method::dilation) {
            const double v = voxel > 0.0 ? voxel : 0.5 * s;
            ctx.counts["dilation_voxel_size_m"] = v;
            mls.setUpsamplingMethod(Mls::VOXEL_GRID_DILATION);
            mls.setDilationVoxelSize(static_cast<float>(v));
            mls.setDilationIterations(iterations);
        } else {
            mls.setUpsamplingMethod(Mls::NONE);
            mls.setCacheMLSResults(true);
        }
        pcl::PointCloud<pcl::PointNormal> out;
        mls.process(out);
        const auto& src = mls.getCorrespondingIndices()->indices;
        if (src.size() != out.size()) throw Error("mls_upsample_pcl: PCL lost its index map");
        Made made =
            method == Method::density ? draw_density(mls, out, src, r, ctx) : collect(out, src);
        return assemble(input, index, made, target, ctx);
    }

    static Made collect(const pcl::PointCloud<pcl::PointNormal>& out, const pcl::Indices& src) {
        std::vector<size_t> order_of(out.size());
        std::iota(order_of.begin(), order_of.end(), size_t{0});
        std::stable_sort(order_of.begin(), order_of.end(),
                         [&](size_t a, size_t b) { return src[a] < src[b]; });
        Made m;
        for (size_t j : order_of) {
            m.points.emplace_back(out[j].x, out[j].y, out[j].z);
            m.normals.emplace_back(out[j].normal_x, out[j].normal_y, out[j].normal_z);
            m.source.push_back(static_cast<size_t>(src[j]));
        }
        return m;
    }

    // PCL's RANDOM_UNIFORM_DENSITY on PCL's cached fits, drawn with seeded generators.
    Made draw_density(const Mls& mls, const pcl::PointCloud<pcl::PointNormal>& out,
                      const pcl::Indices& src, double r, Context& ctx) const {
        const std::vector<pcl::MLSResult>& fits = mls.getMLSResults();
        std::vector<int> own(fits.size(), -1);  // the query point's own projection in `out`
        for (size_t j = 0; j < src.size(); ++j)
            own[static_cast<size_t>(src[j])] = static_cast<int>(j);
        int D = density;
        if (D <= 0) {
            std::vector<int> n;
            for (const auto& f : fits)
                if (f.valid) n.push_back(f.num_neighbors);
            if (n.empty()) throw Error("mls_upsample_pcl: no input point has 3 neighbours");
            std::nth_element(n.begin(), n.begin() + n.size() / 2, n.end());
            D = 2 * static_cast<int>(std::ceil(2.0 * ratio)) * n[n.size() / 2];
        }
        ctx.counts["point_density"] = D;
        const int coeffs = (order + 1) * (order + 2) / 2;
        Made m;
        for (size_t i = 0; i < fits.size(); ++i) {
            const pcl::MLSResult& f = fits[i];
            if (!f.valid || own[i] < 0) continue;
            const int add = static_cast<int>(std::floor(D / 2.0 / f.num_neighbors));
            if (add <= 0) {
                const auto& p = out[static_cast<size_t>(own[i])];
                m.points.emplace_back(p.x, p.y, p.z);
                m.normals.emplace_back(p.normal_x, p.normal_y, p.normal_z);
                m.source.push_back(i);
                continue;
            }
            std::mt19937_64 rng(ctx.seed ^ (0x9E3779B97F4A7C15ull * (i + 1)));
            for (int added = 0; added < add;) {
                const double u = (uniform01(rng) - 0.5) * r, v = (uniform01(rng) - 0.5) * r;
                if (u * u + v * v > r * r / 4) continue;
                const pcl::MLSResult::MLSProjectionResults proj =
                    order > 1 && f.num_neighbors >= 5 * coeffs
                        ? f.projectPointSimpleToPolynomialSurface(u, v)
                        : f.projectPointToMLSPlane(u, v);
                m.points.push_back(proj.point.cast<float>());
                m.normals.push_back(proj.normal.cast<float>());
                m.source.push_back(i);
                ++added;
            }
        }
        return m;
    }

    Cloud assemble(const Cloud& input, const std::vector<size_t>& index, const Made& m,
                   size_t target, Context& ctx) const {
        Cloud cloud = input.empty_like(m.points.size());
        for (size_t j = 0; j < m.points.size(); ++j) {
            const size_t s = index[m.source[j]];
            cloud.push_from(input, s);
            cloud.points.back() = m.points[j];
            if (!input.has_normals()) continue;
            const Vec3f& n = m.normals[j];
            cloud.normals.back() = n.dot(input.normals[s]) < 0.f ? Vec3f(-n) : n;
        }
        return fit_to_target(std::move(cloud), target, ctx, "mls_upsample_pcl");
    }
};

PCB_REGISTER_UPSAMPLER(
    "mls_upsample_pcl", MlsUpsamplePcl, 1,
    "PCL MovingLeastSquares upsampling (local plane grid, random density, voxel dilation)",
    ratio_param(),
    param("method", "sample_local_plane",
          one_of({"sample_local_plane", "random_uniform_density", "voxel_grid_dilation"}),
          "PCL's upsampling method (see mls_upsample_pcl.cpp)"),
    param("search_radius_m", 0.0, at_least(0.0),
          "neighbourhood radius of each MLS fit; 0 = 7 x the mean nearest-neighbour spacing", "m"),
    param("polynomial_order", 2, in_range(1, 5), "order of the fitted polynomial (1 = plane)"),
    param("upsampling_radius_m", 0.0, at_least(0.0),
          "sample_local_plane: radius of each point's grid disc; 0 = 2 x the spacing", "m"),
    param("upsampling_step_m", 0.0, at_least(0.0),
          "sample_local_plane: grid step; 0 = radius / m, the smallest m giving >= 2 x ratio "
          "points per disc",
          "m"),
    param("point_density", 0, at_least(0),
          "random_uniform_density: PCL's desired points in the search radius (a point with n "
          "neighbours makes floor(D / 2 / n)); 0 = 2 x ceil(2 x ratio) x the median n"),
    param("dilation_voxel_size_m", 0.0, at_least(0.0),
          "voxel_grid_dilation: voxel edge; 0 = half the spacing", "m"),
    param("dilation_iterations", 1, in_range(0, 20),
          "voxel_grid_dilation: dilations of the occupied voxels (PCL's default is 4)"));

}  // namespace
}  // namespace pcb
