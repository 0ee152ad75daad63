// Surface metrics (docs/metrics.md "Surface distances", "Normal error") through the registry: exact
// synthetic cases and brute-force twins of chamfer_l1_avg, chamfer_l2sq_sum, hausdorff, fscore,
// deviation (point-to-triangle over every triangle), deviation_pts and normal_err.
// Golden values and EMD: test_surface_metrics_golden.cpp; pooling, cache, errors:
// test_surface_metrics_pool.cpp.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/error.hpp"
#include "core/random.hpp"
#include "core/registry.hpp"
#include "tests/metric_test_util.hpp"

namespace pcb {
namespace {

using namespace test;  // tests/metric_test_util.hpp

double mean(const std::vector<double>& v) {
    double s = 0;
    for (double x : v) s += x;
    return s / v.size();
}
double pop_std(const std::vector<double>& v) {
    const double m = mean(v);
    double s = 0;
    for (double x : v) s += (x - m) * (x - m);
    return std::sqrt(s / v.size());
}
double vmax(const std::vector<double>& v) { return *std::max_element(v.begin(), v.end()); }
double share_within(const std::vector<double>& v, double tau) {
    return double(std::count_if(v.begin(), v.end(), [tau](double x) { return x <= tau; })) /
           v.size();
}

std::string at_tau(const std::string& name, double tau) { return name + "@" + json(tau).dump(); }

TEST(SurfaceMetrics, IdenticalSetsAreZeroDistanceAndFullScore) {
    const Cloud p = random_cloud(400, 1);
    const auto in = input(&p, &p);
    EXPECT_EQ(at(compute("chamfer_l1_avg", in), "chamfer_l1_avg"), 0.0);
    EXPECT_EQ(at(compute("hausdorff", in), "hausdorff"), 0.0);
    EXPECT_EQ(at(compute("chamfer_l2sq_sum", in), "chamfer_l2sq_sum"), 0.0);
    const Values f = compute("fscore", in, {{"tau", 0.01}});
    EXPECT_EQ(at(f, "fscore@0.01"), 1.0);
    EXPECT_EQ(at(f, "precision@0.01"), 1.0);
    EXPECT_EQ(at(f, "recall@0.01"), 1.0);
    EXPECT_EQ(at(compute("fscore", in), "fscore@0.01"), 1.0);  // tau defaults to 0.01
}

// A non-finite point in P or G is an error naming the metric and the point, for every surface
// distance (before: Chamfer NaN, F-score a silent miss, Hausdorff depending on the point order).
TEST(SurfaceMetrics, NonFinitePointsAreErrorsNamingThem) {
    const Cloud g = random_cloud(200, 2);
    Cloud p = random_cloud(200, 3);
    p.points[17].y() = std::numeric_limits<float>::quiet_NaN();
    for (const char* m : {"chamfer_l1_avg", "hausdorff", "fscore", "chamfer_l2sq_sum"}) {
        for (const bool in_p : {true, false}) {
            SCOPED_TRACE(std::string(m) + (in_p ? " P" : " G"));
            try {
                compute(m, in_p ? input(&p, &g) : input(&g, &p));
                ADD_FAILURE() << "no error";
            } catch (const Error& e) {
                const std::string what = e.what();
                EXPECT_NE(what.find(m), std::string::npos) << what;
                EXPECT_NE(what.find("index 17"), std::string::npos) << what;
                EXPECT_NE(what.find(in_p ? "method output P" : "ground truth G"), std::string::npos)
                    << what;
            }
        }
    }
}

// A 6 x 6 x 6 grid with spacing 1 and the same grid shifted by t (dyadic, |t| = 0.286...):
// every point's nearest neighbour is its shifted twin, at distance |t|.
TEST(SurfaceMetrics, ShiftedGridGivesTheShift) {
    const Vec3f t(0.125f, 0.25f, -0.0625f);
    const double len = t.cast<double>().norm();
    Cloud p, g;
    for (int i = 0; i < 6; ++i)
        for (int j = 0; j < 6; ++j)
            for (int k = 0; k < 6; ++k) {
                p.points.emplace_back(float(i), float(j), float(k));
                g.points.push_back(p.points.back() + t);
            }
    for (const auto& in : {input(&p, &g), input(&g, &p)}) {
        EXPECT_NEAR(at(compute("chamfer_l1_avg", in), "chamfer_l1_avg"), len, 1e-12);
        EXPECT_NEAR(at(compute("hausdorff", in), "hausdorff"), len, 1e-12);
        for (double tau : {len * (1 - 1e-9), 0.01, 0.1}) {
            const Values f = compute("fscore", in, {{"tau", tau}});
            EXPECT_EQ(at(f, at_tau("precision", tau)), 0.0) << tau;
            EXPECT_EQ(at(f, at_tau("recall", tau)), 0.0) << tau;
            EXPECT_EQ(at(f, at_tau("fscore", tau)), 0.0) << tau;  // P + R = 0 -> F = 0
        }
        for (double tau : {len, len * (1 + 1e-9), 1.0}) {  // d <= tau counts
            const Values f = compute("fscore", in, {{"tau", tau}});
            EXPECT_EQ(at(f, at_tau("precision", tau)), 1.0) << tau;
            EXPECT_EQ(at(f, at_tau("recall", tau)), 1.0) << tau;
            EXPECT_EQ(at(f, at_tau("fscore", tau)), 1.0) << tau;
        }
    }
}

// Points on a 1/1024 grid so that scaling by powers of two and dyadic shifts are exact in float.
Cloud grid_cloud(size_t n, uint64_t seed) {
    std::mt19937_64 rng(seed);
    Cloud c;
    for (size_t i = 0; i < n; ++i)
        c.points.emplace_back(float(uniform_index(rng, 1024)) / 1024,
                              float(uniform_index(rng, 1024)) / 1024,
                              float(uniform_index(rng, 1024)) / 1024);
    return c;
}

Cloud affine(const Cloud& c, float s, const Vec3f& t) {
    Cloud out;
    for (const auto& p : c.points) out.points.push_back(s * p + t);
    return out;
}

TEST(SurfaceMetrics, ChamferL2sqSumInvariantToScaleAndShiftOfEachCloud) {
    const Cloud p = grid_cloud(500, 2), g = grid_cloud(700, 3);
    const double base = at(compute("chamfer_l2sq_sum", input(&p, &g)), "chamfer_l2sq_sum");
    EXPECT_GT(base, 0.0);
    const Cloud p1 = affine(p, 4, Vec3f(8, -2, 1)), g1 = affine(g, 4, Vec3f(8, -2, 1));
    const Cloud p2 = affine(p, 0.5f, Vec3f(-3, 0.5f, 16)), g2 = affine(g, 32, Vec3f(64, 2, -8));
    for (const auto& pair : {std::make_pair(&p1, &g1), std::make_pair(&p2, &g2)}) {
        const double v =
            at(compute("chamfer_l2sq_sum", input(pair.first, pair.second)), "chamfer_l2sq_sum");
        EXPECT_NEAR(v, base, 1e-6 * base);
    }
    // chamfer_l1_avg works in raw coordinates: it scales with both clouds.
    const double l1 = at(compute("chamfer_l1_avg", input(&p, &g)), "chamfer_l1_avg");
    EXPECT_NEAR(at(compute("chamfer_l1_avg", input(&p1, &g1)), "chamfer_l1_avg"), 4 * l1,
                1e-9 * l1);
}

// x <- (x - mean) / max ||x - mean||, in double.
Cloud normalise_by_hand(const Cloud& c) {
    Vec3d m = Vec3d::Zero();
    for (const auto& p : c.points) m += p.cast<double>();
    m /= double(c.size());
    double r = 0;
    for (const auto& p : c.points) r = std::max(r, (p.cast<double>() - m).norm());
    if (r == 0) r = 1;  // a single point (or all equal): it sits at the centre
    Cloud out;
    for (const auto& p : c.points) out.points.push_back(((p.cast<double>() - m) / r).cast<float>());
    return out;
}

class SurfaceMetricsSizes : public ::testing::TestWithParam<size_t> {};

TEST_P(SurfaceMetricsSizes, PointMetricsMatchBruteForce) {
    const size_t n = GetParam();
    const Cloud p = random_cloud(n, 10 + n), g = random_cloud(n + n / 3 + 7, 20 + n, 1.1);
    const auto pg = brute_nn(p, g), gp = brute_nn(g, p);
    const auto in = input(&p, &g);
    const double cd = 0.5 * (mean(pg) + mean(gp));
    EXPECT_NEAR(at(compute("chamfer_l1_avg", in), "chamfer_l1_avg"), cd, 1e-12 * cd);
    const double h = std::max(vmax(pg), vmax(gp));
    EXPECT_NEAR(at(compute("hausdorff", in), "hausdorff"), h, 1e-12 * h);

    const Cloud pn = normalise_by_hand(p), gn = normalise_by_hand(g);
    double l2 = 0;
    for (double d : brute_nn(pn, gn)) l2 += d * d / pn.size();
    for (double d : brute_nn(gn, pn)) l2 += d * d / gn.size();
    EXPECT_NEAR(at(compute("chamfer_l2sq_sum", in), "chamfer_l2sq_sum"), l2, 1e-6 * l2);

    for (double tau : {0.5 * mean(pg), mean(pg), 1.5 * mean(gp), 0.01}) {
        const Values f = compute("fscore", in, {{"tau", tau}});
        const double prec = share_within(pg, tau), rec = share_within(gp, tau);
        const double fs = prec + rec > 0 ? 2 * prec * rec / (prec + rec) : 0.0;
        EXPECT_DOUBLE_EQ(at(f, at_tau("precision", tau)), prec) << tau;
        EXPECT_DOUBLE_EQ(at(f, at_tau("recall", tau)), rec) << tau;
        EXPECT_NEAR(at(f, at_tau("fscore", tau)), fs, 1e-14) << tau;
    }

    // Without a mesh the deviation falls back to d(p, G) and says so in the value names.
    const Values dev = compute("deviation", in);
    EXPECT_NEAR(at(dev, "deviation_pts_mean"), mean(pg), 1e-12 * mean(pg));
    EXPECT_NEAR(at(dev, "deviation_pts_std"), pop_std(pg), 1e-9 * pop_std(pg));
    EXPECT_NEAR(at(dev, "deviation_pts_max"), vmax(pg), 1e-12 * vmax(pg));
    EXPECT_EQ(dev.count("deviation_mean"), 0u);

    auto one = in, four = in;  // the thread count changes nothing
    one.threads = 1, four.threads = 4;
    for (const std::string metric : {"chamfer_l1_avg", "chamfer_l2sq_sum", "hausdorff", "fscore"})
        EXPECT_EQ(compute(metric, one), compute(metric, four)) << metric;
}

INSTANTIATE_TEST_SUITE_P(SurfaceMetrics, SurfaceMetricsSizes, ::testing::Values(1, 50, 500, 3000));

// Reference closest point on a triangle: plane projection when inside, else the best edge clamp.
Vec3d ref_segment(const Vec3d& p, const Vec3d& a, const Vec3d& b) {
    const Vec3d ab = b - a;
    const double l2 = ab.squaredNorm();
    return l2 == 0 ? a : Vec3d(a + std::clamp((p - a).dot(ab) / l2, 0.0, 1.0) * ab);
}
double ref_tri_dist(const Vec3d& p, const Vec3d& a, const Vec3d& b, const Vec3d& c) {
    const Vec3d n = (b - a).cross(c - a);
    const double n2 = n.squaredNorm();
    if (n2 > 0) {
        const Vec3d q = p - n * (n.dot(p - a) / n2);
        const double u = n.dot((c - b).cross(q - b)) / n2, v = n.dot((a - c).cross(q - c)) / n2;
        if (u >= 0 && v >= 0 && 1 - u - v >= 0) return (q - p).norm();
    }
    return std::min({(ref_segment(p, a, b) - p).norm(), (ref_segment(p, b, c) - p).norm(),
                     (ref_segment(p, c, a) - p).norm()});
}
Vec3d vert(const Mesh& m, size_t t, int k) { return m.vertices[m.triangles[t][k]].cast<double>(); }
// Distance to the surface and the (first) closest triangle, over every triangle.
std::pair<double, size_t> brute_surface(const Mesh& m, const Vec3f& pf) {
    const Vec3d p = pf.cast<double>();
    std::pair<double, size_t> best{std::numeric_limits<double>::infinity(), 0};
    for (size_t t = 0; t < m.triangles.size(); ++t)
        best = std::min(best, {ref_tri_dist(p, vert(m, t, 0), vert(m, t, 1), vert(m, t, 2)), t});
    return best;
}

// A height field z = 0.2 sin(3x) cos(2y) over [0,1]^2, k x k cells, two triangles each.
Mesh height_field(int k) {
    Mesh m;
    for (int j = 0; j <= k; ++j)
        for (int i = 0; i <= k; ++i) {
            const double x = double(i) / k, y = double(j) / k;
            m.vertices.emplace_back(x, y, 0.2 * std::sin(3 * x) * std::cos(2 * y));
        }
    for (int j = 0; j < k; ++j)
        for (int i = 0; i < k; ++i) {
            const int32_t v = j * (k + 1) + i;
            m.triangles.push_back({v, v + 1, v + k + 2});
            m.triangles.push_back({v, v + k + 2, v + k + 1});
        }
    return m;
}

Vec3d tri_normal(const Mesh& m, size_t t) {
    return (vert(m, t, 1) - vert(m, t, 0)).cross(vert(m, t, 2) - vert(m, t, 0)).normalized();
}

// Points on triangle interiors (barycentric weights >= 0.15), pushed off along the normal.
Cloud points_on(const Mesh& m, size_t n, double offset, uint64_t seed) {
    std::mt19937_64 rng(seed);
    Cloud c;
    for (size_t i = 0; i < n; ++i) {
        const size_t t = uniform_index(rng, m.triangles.size());
        double u = uniform01(rng), v = uniform01(rng);
        if (u + v > 1) u = 1 - u, v = 1 - v;
        u = 0.15 + 0.55 * u, v = 0.15 + 0.55 * v;  // every weight >= 0.15
        const Vec3d s = (1 - u - v) * vert(m, t, 0) + u * vert(m, t, 1) + v * vert(m, t, 2);
        c.points.push_back(
            (s + offset * (2 * uniform01(rng) - 1) * tri_normal(m, t)).cast<float>());
    }
    return c;
}

TEST_P(SurfaceMetricsSizes, DeviationMatchesBruteForcePointToTriangle) {
    const size_t n = GetParam();
    const Mesh m = height_field(12);
    Cloud p = points_on(m, n, 0.05, 30 + n);
    p.points.push_back(Vec3f(2, 2, 1));  // far from the surface: the max
    std::vector<double> d;
    for (const auto& x : p.points) d.push_back(brute_surface(m, x).first);
    const Values v = compute("deviation", input(&p, nullptr, &m));
    EXPECT_NEAR(at(v, "deviation_mean"), mean(d), 1e-12 * mean(d));
    EXPECT_NEAR(at(v, "deviation_std"), pop_std(d), 1e-9 * pop_std(d));
    EXPECT_NEAR(at(v, "deviation_max"), vmax(d), 1e-12 * vmax(d));
    EXPECT_EQ(v.count("deviation_pts_mean"), 0u);
    auto one = input(&p, nullptr, &m), four = one;
    one.threads = 1, four.threads = 4;
    EXPECT_EQ(compute("deviation", one), compute("deviation", four));
}

// Unsigned angle in degrees between a and b: min(theta, 180 - theta), theta from atan2.
double ref_angle(const Vec3d& a, const Vec3d& b) {
    const double th = std::atan2(a.cross(b).norm(), a.dot(b)) * 180 / M_PI;
    return std::min(th, 180 - th);
}

// n rotated by `deg` about a random perpendicular axis, flipped half the time, random length.
Vec3f noisy(const Vec3d& n, double deg, std::mt19937_64& rng) {
    const Vec3d axis = n.cross(Vec3d(normal01(rng), normal01(rng), normal01(rng))).normalized();
    Vec3d r = Eigen::AngleAxisd(deg * M_PI / 180, axis) * n;
    if (uniform01(rng) < 0.5) r = -r;
    return (r * (0.5 + 2 * uniform01(rng))).cast<float>();
}

struct NormalStats {
    double mean, median, rms;
};
NormalStats stats_of(std::vector<double> e) {
    std::sort(e.begin(), e.end());
    const size_t k = e.size() / 2;
    const double med = e.size() % 2 ? e[k] : 0.5 * (e[k - 1] + e[k]);
    double sq = 0;
    for (double x : e) sq += x * x;
    return {mean(e), med, std::sqrt(sq / e.size())};
}

void expect_normal_err(const Values& v, const NormalStats& s) {
    EXPECT_NEAR(at(v, "normal_err_mean_deg"), s.mean, 1e-5);
    EXPECT_NEAR(at(v, "normal_err_median_deg"), s.median, 1e-5);
    EXPECT_NEAR(at(v, "normal_err_rms_deg"), s.rms, 1e-5);
}

TEST_P(SurfaceMetricsSizes, NormalErrorOnMeshMatchesBruteForce) {
    const size_t n = GetParam();
    const Mesh m = height_field(10);
    Cloud p = points_on(m, n, 0.002, 40 + n);
    std::mt19937_64 rng(50 + n);
    std::vector<double> ref, drawn;
    for (const auto& x : p.points) {
        const Vec3d tn = tri_normal(m, brute_surface(m, x).second);
        const double deg = 85 * uniform01(rng);
        p.normals.push_back(noisy(tn, deg, rng));
        ref.push_back(ref_angle(p.normals.back().cast<double>(), tn));
        drawn.push_back(deg);
    }
    const Values v = compute("normal_err", input(&p, nullptr, &m));
    expect_normal_err(v, stats_of(ref));
    EXPECT_NEAR(at(v, "normal_err_mean_deg"), mean(drawn), 1e-3);  // the angles drawn
}

TEST_P(SurfaceMetricsSizes, NormalErrorWithoutMeshUsesNearestGroundTruthNormal) {
    const size_t n = GetParam();
    Cloud g = random_cloud(n + 20, 60 + n), p = random_cloud(n, 70 + n);
    std::mt19937_64 rng(80 + n);
    for (size_t i = 0; i < g.size(); ++i)
        g.normals.push_back(Vec3d(normal01(rng), normal01(rng), normal01(rng)).cast<float>());
    std::vector<double> ref;
    for (const auto& x : p.points) {
        size_t best = 0;
        for (size_t j = 1; j < g.size(); ++j)
            if ((g.points[j] - x).squaredNorm() < (g.points[best] - x).squaredNorm()) best = j;
        const Vec3d gn = g.normals[best].cast<double>();
        p.normals.push_back(noisy(gn.normalized(), 90 * uniform01(rng), rng));
        ref.push_back(ref_angle(p.normals.back().cast<double>(), gn));
    }
    expect_normal_err(compute("normal_err", input(&p, &g)), stats_of(ref));
}

}  // namespace
}  // namespace pcb
