// Surface metrics: the pooled aggregate (MetricOutput::pool over the runs' sufficient statistics
// equals the value over all points of all shapes), normals of degenerate faces, the shared
// per-run cache, and error cases.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/error.hpp"
#include "core/random.hpp"
#include "core/registry.hpp"
#include "metrics/cache.hpp"
#include "tests/metric_test_util.hpp"

namespace pcb {
namespace {

using namespace test;  // tests/metric_test_util.hpp
using Stats = std::map<std::string, std::map<std::string, double>>;

// Distance from p to triangle (a, b, c): plane projection when inside, else the best edge.
double seg_dist(const Vec3d& p, const Vec3d& a, const Vec3d& b) {
    const Vec3d ab = b - a;
    const double l2 = ab.squaredNorm();
    const double t = l2 == 0 ? 0 : std::clamp((p - a).dot(ab) / l2, 0.0, 1.0);
    return (a + t * ab - p).norm();
}
double surface_dist(const Mesh& m, const Vec3f& pf) {
    const Vec3d p = pf.cast<double>();
    double best = std::numeric_limits<double>::infinity();
    for (const auto& t : m.triangles) {
        const Vec3d a = m.vertices[t[0]].cast<double>(), b = m.vertices[t[1]].cast<double>(),
                    c = m.vertices[t[2]].cast<double>();
        const Vec3d n = (b - a).cross(c - a);
        const double n2 = n.squaredNorm();
        double d = std::min({seg_dist(p, a, b), seg_dist(p, b, c), seg_dist(p, c, a)});
        if (n2 > 0) {
            const Vec3d q = p - n * (n.dot(p - a) / n2);
            const double u = n.dot((c - b).cross(q - b)) / n2, v = n.dot((a - c).cross(q - c)) / n2;
            if (u >= 0 && v >= 0 && 1 - u - v >= 0) d = std::min(d, (q - p).norm());
        }
        best = std::min(best, d);
    }
    return best;
}

Mesh random_soup(size_t n, double lo, double hi, uint64_t seed) {
    std::mt19937_64 rng(seed);
    Mesh m;
    for (size_t i = 0; i < 3 * n; ++i)
        m.vertices.emplace_back(lo + (hi - lo) * uniform01(rng), lo + (hi - lo) * uniform01(rng),
                                lo + (hi - lo) * uniform01(rng));
    for (size_t i = 0; i < n; ++i) {
        const auto v = static_cast<int32_t>(3 * i);
        m.triangles.push_back({v, v + 1, v + 2});
    }
    return m;
}

double sum(const std::vector<double>& v) {
    double s = 0;
    for (double x : v) s += x;
    return s;
}
double hits(const std::vector<double>& v, double tau) {
    return double(std::count_if(v.begin(), v.end(), [tau](double x) { return x <= tau; }));
}

// Two shapes of different sizes and scales: pooled and mean-of-shapes values differ.
TEST(SurfaceMetricsPool, PoolFunctionsEqualTheValueOverAllPoints) {
    const Cloud p1 = random_cloud(120, 1), g1 = random_cloud(400, 2);
    const Cloud p2 = random_cloud(900, 3, 2.5, 3), g2 = random_cloud(150, 4, 2.5, 3);
    const Mesh m1 = random_soup(30, 0, 1, 5), m2 = random_soup(8, 3, 5.5, 6);
    const double tau = 0.08;
    const std::string at_tau = "@" + json(tau).dump();

    Stats s1, s2;
    Values v1, v2;
    for (auto [p, g, m, stats, vals] :
         {std::make_tuple(&p1, &g1, &m1, &s1, &v1), std::make_tuple(&p2, &g2, &m2, &s2, &v2)}) {
        auto in = input(p, g, m);
        in.pool_stats = stats;
        for (const auto& [metric, params] :
             std::vector<std::pair<std::string, json>>{{"chamfer_l1_avg", json::object()},
                                                       {"fscore", {{"tau", tau}}},
                                                       {"deviation", json::object()}})
            for (const auto& kv : compute(metric, in, params)) (*vals)[kv.first] = kv.second;
    }

    // By hand: all points of both shapes, each measured against its own shape.
    std::vector<double> pg, gp, dev;
    for (auto [p, g, m] : {std::make_tuple(&p1, &g1, &m1), std::make_tuple(&p2, &g2, &m2)}) {
        for (double d : brute_nn(*p, *g)) pg.push_back(d);
        for (double d : brute_nn(*g, *p)) gp.push_back(d);
        for (const auto& x : p->points) dev.push_back(surface_dist(*m, x));
    }
    const double np = pg.size(), ng = gp.size();
    const double prec = hits(pg, tau) / np, rec = hits(gp, tau) / ng;
    const double dmean = sum(dev) / dev.size();
    double dss = 0;
    for (double d : dev) dss += (d - dmean) * (d - dmean);
    const std::map<std::string, double> want = {
        {"chamfer_l1_avg", 0.5 * (sum(pg) / np + sum(gp) / ng)},
        {"fscore" + at_tau, 2 * prec * rec / (prec + rec)},
        {"precision" + at_tau, prec},
        {"recall" + at_tau, rec},
        {"deviation_mean", dmean},
        {"deviation_std", std::sqrt(dss / dev.size())},
    };
    for (const auto& [name, value] : want) {
        SCOPED_TRACE(name);
        const MetricOutput* out = Registry::get().output_for(name);
        ASSERT_NE(out, nullptr);
        ASSERT_TRUE(bool(out->pool)) << "no pool function";
        ASSERT_EQ(s1.count(name), 1u) << "run 1 recorded no stats";
        ASSERT_EQ(s2.count(name), 1u) << "run 2 recorded no stats";
        const double pooled = out->pool({s1.at(name), s2.at(name)});
        EXPECT_NEAR(pooled, value, 1e-9 * std::fabs(value));
        EXPECT_NEAR(out->pool({s1.at(name)}), at(v1, name), 1e-9 * std::fabs(at(v1, name)));
        const double plain = 0.5 * (at(v1, name) + at(v2, name));
        EXPECT_GT(std::fabs(plain - pooled), 1e-3 * std::fabs(pooled)) << "mean of shapes";
    }
}

// Pooled deviation_pts_* (no mesh) and normal_err_{mean,rms}_deg over two shapes.
TEST(SurfaceMetricsPool, DeviationPtsAndNormalErrorPool) {
    Cloud p1 = random_cloud(60, 21), p2 = random_cloud(500, 22, 2, 1);
    const Cloud g1 = random_cloud(300, 23), g2 = random_cloud(100, 24, 2, 1);
    const Mesh m1 = random_soup(20, 0, 1, 25), m2 = random_soup(6, 1, 3, 26);
    std::mt19937_64 rng(27);
    Stats s1, s2;
    std::vector<double> dev, err;
    for (auto [p, g, m, stats] :
         {std::make_tuple(&p1, &g1, &m1, &s1), std::make_tuple(&p2, &g2, &m2, &s2)}) {
        // Normals tilted from z by up to 90 degrees (z up to a sign: unsigned angle to z).
        for (size_t i = 0; i < p->size(); ++i) {
            const double th = M_PI / 2 * uniform01(rng) * (p == &p1 ? 0.3 : 1);
            p->normals.emplace_back(std::sin(th), 0, std::cos(th));
        }
        for (double d : brute_nn(*p, *g)) dev.push_back(d);
        auto in = input(p, g);
        in.pool_stats = stats;
        compute("deviation", in);  // no mesh: deviation_pts_*
        Mesh flat = *m;            // every triangle in a plane z = const: normal +-z
        for (auto& v : flat.vertices) v.z() = m == &m1 ? 0.5f : 2.0f;
        in.mesh = &flat;
        compute("normal_err", in);
        for (const auto& n : p->normals)
            err.push_back(std::acos(std::min(1.0, std::fabs(double(n.z()) / n.norm()))) * 180 /
                          M_PI);
    }
    const double dm = sum(dev) / dev.size(), em = sum(err) / err.size();
    double dss = 0, ess = 0;
    for (double d : dev) dss += (d - dm) * (d - dm);
    for (double e : err) ess += e * e;
    const std::map<std::string, double> want = {
        {"deviation_pts_mean", dm},
        {"deviation_pts_std", std::sqrt(dss / dev.size())},
        {"normal_err_mean_deg", em},
        {"normal_err_rms_deg", std::sqrt(ess / err.size())}};
    for (const auto& [name, value] : want) {
        SCOPED_TRACE(name);
        const MetricOutput* out = Registry::get().output_for(name);
        ASSERT_NE(out, nullptr);
        ASSERT_TRUE(bool(out->pool)) << "no pool function";
        ASSERT_TRUE(s1.count(name) && s2.count(name)) << "no stats recorded";
        EXPECT_NEAR(out->pool({s1.at(name), s2.at(name)}), value, 1e-5 * value);
    }
}

// A zero-area face has no normal: the normal at a point of the surface is that of the real face
// through it. Here a degenerate face (v0, v1, v1) lies on the edge v0-v1 of a unit square.
TEST(SurfaceMetricsNormals, DegenerateFaceLendsNoNormal) {
    Mesh m;
    m.vertices = {Vec3f(0, 0, 0), Vec3f(1, 0, 0), Vec3f(1, 1, 0), Vec3f(0, 1, 0)};
    Cloud p;
    for (int i = 1; i < 10; ++i) {
        p.points.emplace_back(0.1f * i, -0.1f, 0.05f);   // closest point on the edge v0-v1
        p.points.emplace_back(0.1f * i, 0.05f, -0.02f);  // above the face (v0, v1, v2)
    }
    const double th = 60 * M_PI / 180;
    p.normals.assign(p.size(), Vec3f(0, float(std::sin(th)), float(std::cos(th))));
    const std::vector<std::vector<std::array<int32_t, 3>>> orders = {
        {{0, 1, 1}, {0, 1, 2}, {0, 2, 3}}, {{0, 1, 2}, {0, 2, 3}, {0, 1, 1}}};
    for (const auto& tris : orders) {
        m.triangles = tris;
        SCOPED_TRACE(::testing::Message() << "degenerate face first: " << (tris[0][2] == 1));
        const Values v = compute("normal_err", input(&p, nullptr, &m));
        EXPECT_NEAR(at(v, "normal_err_mean_deg"), 60.0, 1e-4);
        EXPECT_NEAR(at(v, "normal_err_median_deg"), 60.0, 1e-4);
        EXPECT_NEAR(at(v, "normal_err_rms_deg"), 60.0, 1e-4);
        const Values d = compute("deviation", input(&p, nullptr, &m));
        EXPECT_NEAR(at(d, "deviation_max"), std::sqrt(0.01 + 0.0025), 1e-6);
    }
}

TEST(SurfaceMetricsCache, SharedCacheGivesTheSameValues) {
    const Cloud p = random_cloud(700, 7), g = random_cloud(500, 8);
    const Mesh m = random_soup(50, 0, 1, 9);
    Cloud pn = p;
    std::mt19937_64 rng(10);
    for (size_t i = 0; i < pn.size(); ++i)
        pn.normals.push_back(Vec3d(normal01(rng), normal01(rng), normal01(rng)).cast<float>());
    const auto plain = input(&pn, &g, &m);
    auto cached = plain;
    cached.cache = make_metric_cache();
    for (const std::string metric :
         {"chamfer_l1_avg", "hausdorff", "fscore", "deviation", "normal_err", "chamfer_l1_avg"}) {
        const Values a = compute(metric, plain), b = compute(metric, cached);
        EXPECT_EQ(a, b) << metric;
    }
    EXPECT_NE(cached.cache->distances, nullptr);
    EXPECT_NE(cached.cache->bvh, nullptr);
    EXPECT_NE(cached.cache->pred_on_mesh, nullptr);
    // hausdorff first, on a fresh cache, then chamfer: the same as well.
    auto fresh = plain;
    fresh.cache = make_metric_cache();
    EXPECT_EQ(compute("hausdorff", fresh), compute("hausdorff", plain));
    EXPECT_EQ(compute("chamfer_l1_avg", fresh), compute("chamfer_l1_avg", plain));
}

TEST(SurfaceMetricsErrors, EmptyOrMissingInputsThrow) {
    const Cloud p = random_cloud(20, 11), empty;
    const Mesh m = random_soup(5, 0, 1, 12);
    for (const std::string metric :
         {"chamfer_l1_avg", "chamfer_l2sq_sum", "hausdorff", "fscore", "deviation", "emd"}) {
        SCOPED_TRACE(metric);
        EXPECT_THROW(compute(metric, input(&empty, &p)), Error);
        EXPECT_THROW(compute(metric, input(&p, &empty)), Error);
        EXPECT_THROW(compute(metric, input(nullptr, &p)), Error);
        EXPECT_THROW(compute(metric, input(&p, nullptr)), Error);
    }
    EXPECT_THROW(compute("deviation", input(&empty, nullptr, &m)), Error);
    Cloud with_normals = random_cloud(3, 13);
    with_normals.normals.assign(3, Vec3f(0, 0, 1));
    EXPECT_THROW(compute("normal_err", input(&empty, &with_normals, &m)), Error);
}

TEST(SurfaceMetricsErrors, MeshWithoutFacesThrows) {
    const Cloud p = random_cloud(20, 14), g = random_cloud(20, 15);
    Mesh no_faces;
    no_faces.vertices = {Vec3f(0, 0, 0), Vec3f(1, 0, 0), Vec3f(0, 1, 0)};
    EXPECT_THROW(compute("deviation", input(&p, &g, &no_faces)), Error);
    EXPECT_THROW(compute("deviation", input(&p, nullptr, &no_faces)), Error);
    Cloud pn = p;
    pn.normals.assign(pn.size(), Vec3f(0, 0, 1));
    EXPECT_THROW(compute("normal_err", input(&pn, nullptr, &no_faces)), Error);
}

TEST(SurfaceMetricsErrors, NormalErrorNeedsNormals) {
    const Cloud p = random_cloud(20, 16), g = random_cloud(30, 17);
    const Mesh m = random_soup(5, 0, 1, 18);
    EXPECT_THROW(compute("normal_err", input(&p, &g, &m)), Error);  // P has no normals
    EXPECT_THROW(compute("normal_err", input(&p, &g)), Error);
    Cloud pn = p;
    pn.normals.assign(pn.size(), Vec3f(0, 0, 1));
    EXPECT_THROW(compute("normal_err", input(&pn, &g)), Error);  // neither mesh nor G normals
    EXPECT_THROW(compute("normal_err", input(&pn, nullptr)), Error);
}

}  // namespace
}  // namespace pcb
