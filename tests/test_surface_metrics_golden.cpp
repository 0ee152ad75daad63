// Surface metrics against the golden values of tests/data/peers/README.md (scipy cKDTree,
// linear_sum_assignment and an exact point-to-triangle in double), and the emd metric through the
// registry: exact twin (tests/hungarian.hpp), size mismatch, seeded resampling.
#include <gtest/gtest.h>

#include "core/error.hpp"
#include "core/io.hpp"
#include "tests/hungarian.hpp"
#include "tests/metric_test_util.hpp"

namespace pcb {
namespace {

using namespace test;  // tests/metric_test_util.hpp

void expect_rel(double got, double want, double rel, const std::string& what) {
    EXPECT_NEAR(got, want, std::fabs(want) * rel) << what;
}

TEST(SurfaceMetricsGolden, ArgcnFandiskChamferL2sqSumAndFscore) {
    const Cloud p = read_cloud(peer("argcn_fandisk_in.xyz"));
    const Cloud g = read_cloud(peer("argcn_fandisk_gt.xyz"));
    ASSERT_EQ(p.size(), 5000u);
    ASSERT_EQ(g.size(), 20000u);
    const auto in = input(&p, &g);
    expect_rel(at(compute("chamfer_l2sq_sum", in), "chamfer_l2sq_sum"), 3.5171425187e-04, 1e-6,
               "chamfer_l2sq_sum");
    const Values f1 = compute("fscore", in, {{"tau", 0.01}});
    expect_rel(at(f1, "fscore@0.01"), 0.4412305215, 1e-6, "fscore@0.01");
    expect_rel(at(f1, "precision@0.01"), 0.7716, 1e-6, "precision@0.01");
    expect_rel(at(f1, "recall@0.01"), 0.30895, 1e-6, "recall@0.01");
    const Values f2 = compute("fscore", in, {{"tau", 0.02}});
    expect_rel(at(f2, "fscore@0.02"), 0.8726846299, 1e-6, "fscore@0.02");
    expect_rel(at(f2, "precision@0.02"), 0.9978, 1e-6, "precision@0.02");
    expect_rel(at(f2, "recall@0.02"), 0.77545, 1e-6, "recall@0.02");
}

TEST(SurfaceMetricsGolden, PuganFandiskDeviation) {
    const Cloud p = read_cloud(peer("pugan_fandisk_out.xyz"));
    const Mesh m = read_mesh(peer("pugan_fandisk.off"));
    ASSERT_EQ(p.size(), 8192u);
    ASSERT_EQ(m.vertices.size(), 2731u);
    ASSERT_EQ(m.triangles.size(), 5458u);
    for (int threads : {1, 3}) {
        auto in = input(&p, nullptr, &m);
        in.threads = threads;
        const Values v = compute("deviation", in);
        expect_rel(at(v, "deviation_mean"), 0.0017211067, 1e-5, "deviation_mean");
        expect_rel(at(v, "deviation_std"), 0.0028952594, 1e-5, "deviation_std");
        expect_rel(at(v, "deviation_max"), 0.0348582622, 1e-5, "deviation_max");
    }
}

Cloud first(const Cloud& c, size_t n) {
    Cloud out;
    out.points.assign(c.points.begin(), c.points.begin() + n);
    return out;
}

TEST(SurfaceMetricsGolden, ArgcnFandiskEmdExact) {
    const Cloud p = first(read_cloud(peer("argcn_fandisk_gt.xyz")), 1000);
    const Cloud g = first(read_cloud(peer("argcn_fandisk_in.xyz")), 1000);
    const double golden = 0.0500306905;
    const double exact = test::exact_emd(p.points, g.points);
    expect_rel(exact, golden, 1e-6, "exact_emd (Hungarian)");
    const Values v = compute("emd", input(&p, &g));
    const double emd = at(v, "emd"), gap = at(v, "emd_gap");
    EXPECT_GE(gap, 0.0);
    EXPECT_LE(gap, 1e-6 * emd * (1 + 1e-9));  // default gap_rel
    EXPECT_GE(emd, exact - 1e-12);            // no bijection beats the optimum
    EXPECT_LE(emd, exact + gap + 1e-12);      // the certified bound holds
    EXPECT_NEAR(emd, golden, gap + 1e-6 * golden);
}

TEST(SurfaceMetricsEmd, EqualSizesMatchHungarian) {
    for (size_t n : {1, 7, 120, 400}) {
        const Cloud p = random_cloud(n, 1 + n), g = random_cloud(n, 2 + n);
        const Values v = compute("emd", input(&p, &g));
        const double exact = test::exact_emd(p.points, g.points);
        EXPECT_GE(at(v, "emd"), exact - 1e-12) << n;
        EXPECT_LE(at(v, "emd"), exact + at(v, "emd_gap") + 1e-12) << n;
        EXPECT_EQ(v.count("emd@random") + v.count("emd@fps"), 0u);
    }
    const Cloud p = random_cloud(50, 3);
    EXPECT_NEAR(at(compute("emd", input(&p, &p)), "emd"), 0.0, 1e-12);
}

TEST(SurfaceMetricsEmd, DifferentSizesNeedResample) {
    const Cloud p = random_cloud(40, 4), g = random_cloud(60, 5);
    for (const auto& in : {input(&p, &g), input(&g, &p)}) {
        try {
            compute("emd", in);  // resample defaults to none
            ADD_FAILURE() << "different sizes without resample must throw";
        } catch (const Error& e) {
            EXPECT_NE(std::string(e.what()).find("resample"), std::string::npos) << e.what();
        }
        EXPECT_THROW(compute("emd", in, {{"resample", "none"}}), Error);
    }
}

TEST(SurfaceMetricsEmd, ResampleNamesTheVariantAndIsSeeded) {
    const Cloud p = random_cloud(80, 6), g = random_cloud(130, 7);
    for (const std::string mode : {"random", "fps"}) {
        SCOPED_TRACE(mode);
        for (const auto& base : {input(&p, &g), input(&g, &p)}) {
            auto in = base;
            in.seed = 42;
            const Values a = compute("emd", in, {{"resample", mode}});
            const Values b = compute("emd", in, {{"resample", mode}});
            EXPECT_EQ(at(a, "emd@" + mode), at(b, "emd@" + mode));
            EXPECT_EQ(at(a, "emd_gap@" + mode), at(b, "emd_gap@" + mode));
            EXPECT_EQ(a.count("emd"), 0u);
            EXPECT_GT(at(a, "emd@" + mode), 0.0);
        }
    }
    // Every subset of 100 copies of one point c is the same: emd = mean ||p - c||, both ways.
    Cloud same;
    same.points.assign(100, Vec3f(0.5f, -0.25f, 2));
    double want = 0;
    for (const auto& x : p.points) want += (x - same.points[0]).cast<double>().norm() / p.size();
    for (const std::string mode : {"random", "fps"})
        for (const auto& in : {input(&p, &same), input(&same, &p)}) {
            const Values v = compute("emd", in, {{"resample", mode}});
            EXPECT_NEAR(at(v, "emd@" + mode), want, 1e-6 * want + at(v, "emd_gap@" + mode)) << mode;
        }
    // FPS picks every distinct point before any duplicate: G = P twice gives P itself, emd 0.
    Cloud twice = p;
    twice.points.insert(twice.points.end(), p.points.begin(), p.points.end());
    for (uint64_t seed : {1, 2, 3}) {
        auto in = input(&p, &twice);
        in.seed = seed;
        EXPECT_NEAR(at(compute("emd", in, {{"resample", "fps"}}), "emd@fps"), 0.0, 1e-12) << seed;
    }
}

}  // namespace
}  // namespace pcb
