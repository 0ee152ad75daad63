// Filters: voxel_grid (ours) against voxel_grid_pcl (same voxels in the same order, centroids
// within 1e-6, colours exact) on noisy clouds, boundary points, a sparse grid, min_points and
// threads; voxel_grid_open3d, pass_through and uniform_sample_pcl against brute-force twins of
// their documented rules; fps against brute-force FPS over the finite points; mls_smooth_pcl on a
// noisy plane. Every filter keeps the input's optional fields and refuses empty input.
#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "core/error.hpp"
#include "core/fps.hpp"
#include "core/random.hpp"
#include "core/registry.hpp"
#include "fps_brute.hpp"

namespace pcb {
namespace {

Cloud run(const std::string& name, const json& params, const Cloud& in, int threads = 1) {
    const MethodInfo* info = Registry::get().method(name);
    EXPECT_NE(info, nullptr) << name;
    Context ctx{7, threads};
    return info->make_cloud_stage(resolve_params(info->params, params, name))->apply(in, ctx);
}

// n points: a noisy unit shell (sigma 0.01) scaled by `scale`, radial normals, random colours
// and intensity; `fields` picks which optional fields (bit 1 normals, 2 colours, 4 intensity).
Cloud shell(size_t n, uint64_t seed, int fields = 7, float scale = 1.f) {
    std::mt19937_64 rng(seed);
    Cloud c;
    for (size_t i = 0; i < n; ++i) {
        Vec3d d(normal01(rng), normal01(rng), normal01(rng));
        d.normalize();
        c.points.push_back((d * (1.0 + 0.01 * normal01(rng)) * scale).cast<float>());
        const Vec3d tilt(normal01(rng), normal01(rng), normal01(rng));
        if (fields & 1) c.normals.push_back((d + 0.1 * tilt).normalized().cast<float>());
        auto byte = [&] { return static_cast<uint8_t>(uniform_index(rng, 256)); };
        if (fields & 2) c.colors.push_back(Rgb8{byte(), byte(), byte()});
        if (fields & 4) c.intensity.push_back(static_cast<float>(uniform01(rng)));
    }
    return c;
}

void expect_close(const Cloud& a, const Cloud& b, float tol = 1e-6f) {
    ASSERT_EQ(a.size(), b.size());
    ASSERT_EQ(a.normals.size(), b.normals.size());
    ASSERT_EQ(a.colors.size(), b.colors.size());
    ASSERT_EQ(a.intensity.size(), b.intensity.size());
    for (size_t i = 0; i < a.size(); ++i) {
        ASSERT_LE((a.points[i] - b.points[i]).cwiseAbs().maxCoeff(), tol) << i;
        if (a.has_normals()) {
            ASSERT_LE((a.normals[i] - b.normals[i]).norm(), tol) << i;
        }
        if (a.has_colors()) {
            ASSERT_EQ(a.colors[i], b.colors[i]) << i;
        }
        if (a.has_intensity()) {
            ASSERT_NEAR(a.intensity[i], b.intensity[i], tol) << i;
        }
    }
}

bool identical(const Cloud& a, const Cloud& b) {
    return a.points == b.points && a.normals == b.normals && a.colors == b.colors &&
           a.intensity == b.intensity;
}

TEST(VoxelGrid, EqualsPclOnNoisyShellWithEveryFieldCombination) {
    for (int fields : {0, 1, 2, 3, 4, 7}) {
        SCOPED_TRACE(fields);
        const Cloud in = shell(20000, 3 + fields, fields);
        for (double leaf : {0.02, 0.05, 0.13}) {
            const json p = {{"leaf_m", leaf}};
            const Cloud ours = run("voxel_grid", p, in), pcl = run("voxel_grid_pcl", p, in);
            expect_close(ours, pcl);
            EXPECT_LT(ours.size(), in.size());
        }
    }
}

TEST(VoxelGrid, MinPointsDropsSparseVoxelsLikePcl) {
    const Cloud in = shell(30000, 5);
    const json all = {{"leaf_m", 0.05}}, some = {{"leaf_m", 0.05}, {"min_points", 6}};
    const Cloud ours = run("voxel_grid", some, in);
    expect_close(ours, run("voxel_grid_pcl", some, in));
    EXPECT_LT(ours.size(), run("voxel_grid", all, in).size());
    EXPECT_GT(ours.size(), 0u);
    EXPECT_EQ(run("voxel_grid", {{"leaf_m", 0.05}, {"min_points", 1}}, in).size(),
              run("voxel_grid", all, in).size());
}

// Points on (and up to two float steps either side of) the cell boundaries k * leaf: the float cell
// rule sends some of them elsewhere than exact arithmetic would, and ours must follow PCL.
TEST(VoxelGrid, BoundaryPointsLandInPclsCells) {
    const float leaf = 0.1f, inv = 1.0f / leaf;
    Cloud in;
    int differs = 0;
    for (int i = -15; i <= 15; ++i)
        for (int step = -2; step <= 2; ++step) {
            float v = i * leaf;
            for (int k = 0; k < std::abs(step); ++k) v = std::nextafter(v, step * 1e9f);
            in.points.emplace_back(v, 0.5f * v, 0.25f);
            in.points.emplace_back(0.05f, v, -v);
            differs += std::floor(v * inv) != std::floor(double(v) / 0.1);
        }
    EXPECT_GT(differs, 0) << "no boundary case where float and exact cells differ";
    for (auto& p : in.points) in.intensity.push_back(p.x());
    const json p = {{"leaf_m", 0.1}};
    expect_close(run("voxel_grid", p, in), run("voxel_grid_pcl", p, in));
}

// A few clustered points spread over 10 m at a 1 cm leaf: 1e9 cells, so ours takes its sorted
// (sparse) path rather than the dense occupancy bitmap, and must still equal PCL.
TEST(VoxelGrid, SparseGridEqualsPcl) {
    std::mt19937_64 rng(9);
    Cloud in;
    for (int c = 0; c < 300; ++c) {
        const Vec3d centre(10 * uniform01(rng), 10 * uniform01(rng), 10 * uniform01(rng));
        for (int k = 0; k < 8; ++k) {
            const Vec3d off(uniform01(rng), uniform01(rng), uniform01(rng));
            in.points.push_back((centre + 0.01 * off).cast<float>());
            in.colors.push_back(Rgb8{uint8_t(c), uint8_t(k * 30), 9});
        }
    }
    for (int min_points : {0, 2}) {
        const json p = {{"leaf_m", 0.01}, {"min_points", min_points}};
        expect_close(run("voxel_grid", p, in), run("voxel_grid_pcl", p, in));
    }
}

TEST(VoxelGrid, IdenticalForAnyThreadCount) {
    const Cloud in = shell(300000, 11);
    const json p = {{"leaf_m", 0.02}};
    const Cloud one = run("voxel_grid", p, in, 1);
    for (int t : {2, 3, 8}) EXPECT_TRUE(identical(one, run("voxel_grid", p, in, t))) << t;
    expect_close(one, run("voxel_grid_pcl", p, in));
}

TEST(VoxelGrid, TooSmallLeafAndBadInputThrow) {
    Cloud wide = shell(1000, 2, 0, 100.f);  // 200 m across: 2e6^3 cells at 0.1 mm
    for (const char* name : {"voxel_grid", "voxel_grid_pcl"}) {
        try {
            run(name, {{"leaf_m", 1e-4}}, wide);
            ADD_FAILURE() << name << " did not throw";
        } catch (const Error& e) {
            EXPECT_NE(std::string(e.what()).find("larger leaf_m"), std::string::npos) << e.what();
        }
        EXPECT_THROW(run(name, {{"leaf_m", 0.0}}, wide), ManifestError);  // the schema refuses
        EXPECT_THROW(run(name, {{"leaf_m", -1.0}}, wide), ManifestError);
    }
    Cloud with_nan = shell(500, 4);
    with_nan.points[10].x() = NAN;
    const json p = {{"leaf_m", 0.2}};
    expect_close(run("voxel_grid", p, with_nan), run("voxel_grid_pcl", p, with_nan));
}

// Open3D's documented rule, brute force: cell = floor((p - (min - leaf/2)) / leaf) in double,
// means in double, colours from [0, 1] rounded back to bytes, normals not renormalised.
TEST(VoxelGridOpen3d, MatchesItsCellRuleAndCarriesIntensity) {
    const Cloud in = shell(5000, 21);
    const double leaf = 0.1;
    Vec3d lo = in.points[0].cast<double>();
    for (const auto& p : in.points) lo = lo.cwiseMin(p.cast<double>());
    const Vec3d origin = lo - Vec3d::Constant(leaf) * 0.5;
    struct Acc {
        Vec3d p = Vec3d::Zero(), n = Vec3d::Zero(), c = Vec3d::Zero();
        double i = 0;
        int count = 0;
    };
    std::map<std::array<int, 3>, Acc> cells;
    for (size_t k = 0; k < in.size(); ++k) {
        const Vec3d r = (in.points[k].cast<double>() - origin) / leaf;
        Acc& a = cells[{int(std::floor(r.x())), int(std::floor(r.y())), int(std::floor(r.z()))}];
        const Rgb8 c = in.colors[k];
        a.p += in.points[k].cast<double>(), a.n += in.normals[k].cast<double>();
        a.c += Vec3d(c.r / 255.0, c.g / 255.0, c.b / 255.0), a.i += in.intensity[k], ++a.count;
    }
    const Cloud out = run("voxel_grid_open3d", {{"leaf_m", leaf}}, in);
    ASSERT_EQ(out.size(), cells.size());
    ASSERT_TRUE(out.has_normals() && out.has_colors() && out.has_intensity());
    for (size_t j = 0; j < out.size(); ++j) {  // match each output to the nearest brute-force cell
        const Acc* best = nullptr;
        double best_d = 1e9;
        for (const auto& [key, a] : cells) {
            const double d = (a.p / a.count - out.points[j].cast<double>()).norm();
            if (d < best_d) best_d = d, best = &a;
        }
        ASSERT_LT(best_d, 1e-6);
        const double n = best->count;
        EXPECT_LT((best->n / n - out.normals[j].cast<double>()).norm(), 1e-6);
        const Vec3d c = best->c / n * 255.0;
        EXPECT_EQ(out.colors[j], (Rgb8{uint8_t(std::lround(c.x())), uint8_t(std::lround(c.y())),
                                       uint8_t(std::lround(c.z()))}));
        EXPECT_NEAR(out.intensity[j], best->i / n, 1e-6);
    }
    Cloud no_intensity = in;  // plain VoxelDownSample: the same cells in the same order
    no_intensity.intensity.clear();
    EXPECT_EQ(run("voxel_grid_open3d", {{"leaf_m", leaf}}, no_intensity).points, out.points);
}

TEST(PassThrough, MatchesBruteForceWithInclusiveLimitsAndNegative) {
    Cloud in = shell(3000, 8);
    in.points[0].y() = -0.25f, in.points[1].y() = 0.5f;  // exactly on the limits: kept
    in.points[2].y() = std::nextafter(0.5f, 1.f);        // just outside: removed
    in.points[3].z() = NAN;                              // never kept
    for (bool negative : {false, true})
        for (const char* axis2 : {"none", "x"}) {
            const json p = {{"axis", "y"},         {"min_m", -0.25}, {"max_m", 0.5},
                            {"axis2", axis2},      {"min2_m", -0.5}, {"max2_m", 0.1},
                            {"negative", negative}};
            const Cloud out = run("pass_through", p, in);
            Cloud expect = in.empty_like();
            for (size_t i = 0; i < in.size(); ++i) {
                const Vec3f& q = in.points[i];
                if (!q.allFinite()) continue;
                bool inside = q.y() >= -0.25f && q.y() <= 0.5f;
                if (std::string(axis2) == "x") inside = inside && q.x() >= -0.5f && q.x() <= 0.1f;
                if (inside != negative) expect.push_from(in, i);
            }
            EXPECT_TRUE(identical(out, expect)) << negative << axis2;
            EXPECT_GT(out.size(), 0u);
        }
    EXPECT_THROW(run("pass_through", {{"min_m", 1.0}, {"max_m", 0.0}}, in), Error);
    EXPECT_THROW(run("pass_through", {{"axis", "x"}, {"axis2", "x"}}, in), Error);
}

// The fps filter against brute-force FPS over the finite points (the first finite point first),
// mapped back to the input: non-finite points are skipped and never picked.
TEST(Fps, ExactCountEqualsBruteForceOverTheFinitePoints) {
    Cloud in = shell(2000, 12);
    for (size_t i : {0u, 5u, 777u}) in.points[i] = Vec3f(NAN, 0.f, 0.f);
    in.points[1500].z() = INFINITY;
    std::vector<Vec3f> finite;
    std::vector<size_t> where;
    for (size_t i = 0; i < in.size(); ++i)
        if (std::isfinite(in.points[i].x()) && std::isfinite(in.points[i].y()) &&
            std::isfinite(in.points[i].z()))
            finite.push_back(in.points[i]), where.push_back(i);
    ASSERT_EQ(finite.size(), 1996u);
    const Cloud out = run("fps", {{"points", 200}}, in, 2);
    Cloud expect = in.empty_like();
    for (size_t k : test::fps_brute(finite, 200, 0)) expect.push_from(in, where[k]);
    EXPECT_TRUE(identical(out, expect));
    EXPECT_EQ(run("fps", {{"ratio", 0.25}}, in).size(), 499u);            // round(0.25 * 1996)
    EXPECT_EQ(run("fps", {{"points", 9000}}, in).size(), finite.size());  // more keeps all
}

// Brute force of UniformSampling's rule: one kept input point per occupied float cell, the one
// nearest the cell centre up to PCL's +1-biased float comparison (~1e-7 m^2).
TEST(UniformSample, OnePointPerOccupiedCellNearestItsCentre) {
    const Cloud in = shell(20000, 13);
    const float r = 0.05f, inv = 1.0f / r;
    const Cloud out = run("uniform_sample_pcl", {{"radius_m", 0.05}}, in);
    auto cell = [&](const Vec3f& p) {
        return std::array<int, 3>{int(std::floor(p.x() * inv)), int(std::floor(p.y() * inv)),
                                  int(std::floor(p.z() * inv))};
    };
    auto sq_to_centre = [&](const Vec3f& p, const std::array<int, 3>& c) {
        return (p - (Vec3f(c[0], c[1], c[2]) + Vec3f::Constant(0.5f)) * r).squaredNorm();
    };
    std::map<std::array<int, 3>, float> nearest;
    for (const auto& p : in.points) {
        auto [it, fresh] = nearest.emplace(cell(p), sq_to_centre(p, cell(p)));
        if (!fresh) it->second = std::min(it->second, sq_to_centre(p, cell(p)));
    }
    ASSERT_EQ(out.size(), nearest.size());
    std::map<std::array<int, 3>, int> seen;
    size_t k = 0;  // the output is an input-order subset: walk the input alongside it
    for (size_t i = 0; i < in.size() && k < out.size(); ++i) {
        if (in.points[i] != out.points[k]) continue;
        EXPECT_EQ(in.colors[i], out.colors[k]);
        EXPECT_LE(sq_to_centre(out.points[k], cell(out.points[k])),
                  nearest[cell(in.points[i])] + 2e-7f);
        ++seen[cell(out.points[k++])];
    }
    EXPECT_EQ(k, out.size());
    EXPECT_EQ(seen.size(), nearest.size());  // with k == out.size(): one point per cell
}

TEST(Mls, SmoothsNoisyPlaneKeepsCountAndIsThreadInvariant) {
    std::mt19937_64 rng(17);
    Cloud in;
    double before = 0;
    for (int i = 0; i < 4000; ++i) {
        in.points.emplace_back(uniform01(rng), uniform01(rng), 0.003 * normal01(rng));
        in.normals.emplace_back(0.f, 0.f, 1.f);
        in.colors.push_back(Rgb8{uint8_t(i), 1, 2});
        before += double(in.points.back().z()) * in.points.back().z();
    }
    const json p = {{"search_radius_m", 0.08}};
    const Cloud out = run("mls_smooth_pcl", p, in, 1);
    ASSERT_EQ(out.size(), in.size());
    double after = 0;
    for (size_t i = 0; i < out.size(); ++i) {
        after += double(out.points[i].z()) * out.points[i].z();
        EXPECT_EQ(out.colors[i], in.colors[i]);  // input order, the source point's colour
        EXPECT_GT(out.normals[i].z(), 0.9f);     // MLS normal oriented like the input's
    }
    EXPECT_LT(std::sqrt(after), 0.5 * std::sqrt(before));
    EXPECT_TRUE(identical(out, run("mls_smooth_pcl", p, in, 4)));
    in.points.emplace_back(5.f, 5.f, 5.f), in.normals.emplace_back(0, 0, 1),
        in.colors.push_back({});
    EXPECT_EQ(run("mls_smooth_pcl", p, in).size(), in.size() - 1);  // isolated: PCL drops it
    EXPECT_THROW(run("mls_smooth_pcl", {{"search_radius_m", 0.0}}, in), Error);
}

const std::vector<std::pair<std::string, json>>& all_filters() {
    static const std::vector<std::pair<std::string, json>> f = {
        {"voxel_grid", {{"leaf_m", 0.1}}},
        {"voxel_grid_pcl", {{"leaf_m", 0.1}}},
        {"voxel_grid_open3d", {{"leaf_m", 0.1}}},
        {"pass_through", {{"axis", "x"}, {"min_m", 0.0}, {"max_m", 1.0}}},
        {"fps", {{"points", 100}}},
        {"uniform_sample_pcl", {{"radius_m", 0.1}}},
        {"mls_smooth_pcl", {{"search_radius_m", 0.3}}},
        {"random_sample", {{"points", 100}}}};
    return f;
}

TEST(VoxelGridAndEveryOtherFilter, KeepFieldsAndRefuseEmptyInput) {
    for (const auto& [name, params] : all_filters()) {
        SCOPED_TRACE(name);
        for (int fields = 0; fields < 8; ++fields) {
            const Cloud in = shell(2000, 30 + fields, fields);
            const Cloud out = run(name, params, in, 2);
            ASSERT_GT(out.size(), 0u);
            EXPECT_NO_THROW(out.check(name));
            EXPECT_EQ(out.has_normals(), in.has_normals());
            EXPECT_EQ(out.has_colors(), in.has_colors());
            EXPECT_EQ(out.has_intensity(), in.has_intensity());
        }
        try {
            run(name, params, Cloud{});
            ADD_FAILURE() << "no error on empty input";
        } catch (const Error& e) {
            EXPECT_NE(std::string(e.what()).find(name + ": empty input"), std::string::npos);
        }
    }
}

}  // namespace
}  // namespace pcb

namespace pcb {
namespace {

// normals_pcl: on a clean unit sphere the normals are radial (analytic), turned towards the
// viewpoint (the origin: inwards; outside: the near side outwards); other fields are kept and
// existing normals replaced; an isolated point is dropped or kept with a NaN normal.
TEST(NormalsPcl, RadialOnASphereTowardsTheViewpointAndDropsIsolatedPoints) {
    Cloud in = shell(4000, 77, 2 | 4);  // colours and intensity, no normals
    for (auto& p : in.points) p.normalize();
    const Cloud out = run("normals_pcl", {{"radius_m", 0.15}}, in, 2);
    ASSERT_EQ(out.size(), in.size());
    ASSERT_TRUE(out.has_normals() && out.has_colors() && out.has_intensity());
    double worst = 0;
    for (size_t i = 0; i < out.size(); ++i) {
        EXPECT_EQ(out.colors[i], in.colors[i]);
        const Vec3f radial = out.points[i].normalized();
        EXPECT_LT(out.normals[i].dot(radial), 0.f) << "faces the viewpoint at the origin";
        worst = std::max(worst,
                         std::acos(std::min(1.0, double(std::fabs(out.normals[i].dot(radial))))));
    }
    EXPECT_LT(worst * 180.0 / M_PI, 5.0);  // measured 3.7: a random cap is not symmetric
    const Cloud outside = run("normals_pcl", {{"radius_m", 0.15}, {"viewpoint_z_m", 10.0}}, in, 1);
    for (size_t i = 0; i < outside.size(); ++i)
        if (outside.points[i].z() > 0.5f) {
            EXPECT_GT(outside.normals[i].dot(outside.points[i]), 0.f) << i;
        }
    Cloud with = shell(500, 5, 1);  // normals that are replaced
    EXPECT_TRUE(identical(run("normals_pcl", json::object(), with, 1),
                          run("normals_pcl", json::object(), with, 3)));
    with.points.emplace_back(9.f, 9.f, 9.f), with.normals.emplace_back(1.f, 0.f, 0.f);
    const Cloud dropped = run("normals_pcl", {{"radius_m", 0.3}}, with);
    EXPECT_EQ(dropped.size(), with.size() - 1);
    const Cloud kept = run("normals_pcl", {{"radius_m", 0.3}, {"undefined", "keep"}}, with);
    ASSERT_EQ(kept.size(), with.size());
    EXPECT_FALSE(kept.normals.back().allFinite());
}

}  // namespace
}  // namespace pcb
