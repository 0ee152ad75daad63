// Surface-distance metrics against brute force, analytic cases and the golden values of
// tests/data/peers/README.md (scipy cKDTree in double precision).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "core/error.hpp"
#include "core/io.hpp"
#include "core/registry.hpp"
#include "tests/metric_test_util.hpp"

namespace pcb {
namespace {

using namespace test;  // tests/metric_test_util.hpp

Values eval(const std::string& metric, const Cloud& pred, const Cloud& gt) {
    return compute(metric, input(&pred, &gt));
}

double brute_d(const Vec3f& p, const Cloud& s) {
    double best = 1e300;
    for (const auto& q : s.points)
        best = std::min(best, (p.cast<double>() - q.cast<double>()).norm());
    return best;
}

TEST(Metrics, ChamferAndHausdorffMatchBruteForce) {
    const Cloud p = random_cloud(700, 1), g = random_cloud(900, 2);
    double sum_p = 0, sum_g = 0, max_p = 0, max_g = 0;
    for (const auto& x : p.points) sum_p += brute_d(x, g), max_p = std::max(max_p, brute_d(x, g));
    for (const auto& x : g.points) sum_g += brute_d(x, p), max_g = std::max(max_g, brute_d(x, p));
    const double cd = 0.5 * (sum_p / 700 + sum_g / 900);
    EXPECT_NEAR(eval("chamfer_l1_avg", p, g).at("chamfer_l1_avg"), cd, 1e-12);
    EXPECT_NEAR(eval("hausdorff", p, g).at("hausdorff"), std::max(max_p, max_g), 1e-12);
}

TEST(Metrics, AnalyticTwoPointCase) {
    Cloud p, g;
    p.points = {Vec3f(0, 0, 0), Vec3f(1, 0, 0)};
    g.points = {Vec3f(0, 0, 0.5f)};
    const double expected = 0.5 * ((0.5 + std::sqrt(1.25)) / 2 + 0.5);
    EXPECT_NEAR(eval("chamfer_l1_avg", p, g).at("chamfer_l1_avg"), expected, 1e-7);
    EXPECT_NEAR(eval("hausdorff", p, g).at("hausdorff"), std::sqrt(1.25), 1e-7);
    EXPECT_EQ(eval("chamfer_l1_avg", p, p).at("chamfer_l1_avg"), 0.0);
}

TEST(Metrics, EmptyInputsAreErrors) {
    Cloud p = random_cloud(10, 3), empty;
    EXPECT_THROW(eval("chamfer_l1_avg", empty, p), Error);
    EXPECT_THROW(eval("hausdorff", p, empty), Error);
}

TEST(Metrics, GoldenArgcnFandisk) {
    const Cloud p = read_cloud(peer("argcn_fandisk_in.xyz"));
    const Cloud g = read_cloud(peer("argcn_fandisk_gt.xyz"));
    ASSERT_EQ(p.size(), 5000u);
    ASSERT_EQ(g.size(), 20000u);
    const double cd = eval("chamfer_l1_avg", p, g).at("chamfer_l1_avg");
    EXPECT_NEAR(cd, 0.0108622429, 0.0108622429 * 1e-6);
    const double h = eval("hausdorff", p, g).at("hausdorff");
    EXPECT_NEAR(h, 0.0612573192, 0.0612573192 * 1e-6);
}

TEST(Metrics, GoldenPuganFandisk) {
    const Cloud p = read_cloud(peer("pugan_fandisk_out.xyz"));
    const Cloud g = read_cloud(peer("pugan_fandisk_in.xyz"));
    ASSERT_EQ(p.size(), 8192u);
    ASSERT_EQ(g.size(), 2048u);
    EXPECT_NEAR(eval("chamfer_l1_avg", p, g).at("chamfer_l1_avg"), 0.0108422863,
                0.0108422863 * 1e-6);
}

TEST(Metrics, CostValues) {
    const Cloud in = random_cloud(10, 4), out = random_cloud(3, 5);
    MetricInput mi;
    mi.pred = &out;
    mi.input = &in;
    mi.stage_time_s = {{"a", 0.25}, {"b", 0.5}};
    const Params none;
    EXPECT_EQ(Registry::get().metric("points_out")->compute(mi, none).at("points_out"), 3.0);
    EXPECT_EQ(Registry::get().metric("points_in")->compute(mi, none).at("points_in"), 10.0);
    const auto t = Registry::get().metric("time_s")->compute(mi, none);
    EXPECT_EQ(t.at("time_s"), 0.75);
    EXPECT_EQ(t.at("time_s.a"), 0.25);
    EXPECT_TRUE(Registry::get().output_for("time_s.b")->timing);
}

}  // namespace
}  // namespace pcb
