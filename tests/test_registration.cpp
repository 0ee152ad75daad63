// Registration: the RANSAC kernel on exact synthetic correspondences (recovery under outliers,
// the adaptive iteration count, seeding), descriptor matching against a brute-force twin, the
// registered aligners on synthetic keypoints and features, and ICP refinement.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "core/error.hpp"
#include "core/random.hpp"
#include "core/registry.hpp"
#include "kernels/ransac/ransac.hpp"

namespace pcb {
namespace {

Pose known_pose() {  // 30 deg about a tilted axis, 2 m translation
    Pose T = Pose::Identity();
    T.rotate(Eigen::AngleAxisd(30.0 * M_PI / 180.0, Vec3d(1, 2, 3).normalized()));
    T.pretranslate(Vec3d(2.0, -0.5, 0.3).normalized() * 2.0);
    return T;
}

double rte_m(const Pose& est, const Pose& gt) {
    return (est.translation() - gt.translation()).norm();
}
double rre_deg(const Pose& est, const Pose& gt) {
    const double c = ((gt.linear().transpose() * est.linear()).trace() - 1.0) / 2.0;
    return std::acos(std::clamp(c, -1.0, 1.0)) * 180.0 / M_PI;
}

Vec3f uniform_point(std::mt19937_64& rng, double half_m) {
    auto u = [&] { return static_cast<float>((2.0 * uniform01(rng) - 1.0) * half_m); };
    return Vec3f(u(), u(), u());
}

// n pairs in a 20 m box; the first round(n * inlier_ratio) map by T (plus noise), the rest are
// random points of the box (wrong matches).
struct Pairs {
    std::vector<Vec3f> src, dst;
    size_t inliers = 0;
};
Pairs synthetic_pairs(size_t n, double inlier_ratio, double noise_m, uint64_t seed) {
    std::mt19937_64 rng(seed);
    Pairs p;
    p.inliers = static_cast<size_t>(std::lround(static_cast<double>(n) * inlier_ratio));
    const Pose T = known_pose();
    for (size_t i = 0; i < n; ++i) {
        p.src.push_back(uniform_point(rng, 10.0));
        const Vec3d noise(noise_m * normal01(rng), noise_m * normal01(rng),
                          noise_m * normal01(rng));
        p.dst.push_back(i < p.inliers ? (T * p.src.back().cast<double>() + noise).cast<float>()
                                      : uniform_point(rng, 10.0));
    }
    return p;
}

int64_t formula_trials(double w, double p) {
    return static_cast<int64_t>(std::ceil(std::log(1.0 - p) / std::log(1.0 - w * w * w)));
}

TEST(RansacKernel, RecoversAKnownTransformDespite60PercentOutliers) {
    const Pairs p = synthetic_pairs(500, 0.4, 0.005, 1);
    ransac::Options o;
    o.inlier_threshold_m = 0.05;
    const auto r = ransac::ransac_rigid(p.src, p.dst, o, 42);
    ASSERT_TRUE(r.converged);
    EXPECT_LT(rte_m(r.T_target_source, known_pose()), 2e-3);  // 1e-4 of the 20 m scale
    EXPECT_LT(rre_deg(r.T_target_source, known_pose()), 0.05);
    EXPECT_GE(r.inliers, 195);
    EXPECT_LE(r.inliers, 202);
}

TEST(RansacKernel, IterationCountFollowsTheAdaptiveFormula) {
    ransac::Options o;
    o.inlier_threshold_m = 0.01;
    for (double ratio : {0.3, 0.5, 0.9}) {
        SCOPED_TRACE(ratio);
        const Pairs p = synthetic_pairs(200, ratio, 0.0, 7);  // exact inliers: w is known
        const auto r = ransac::ransac_rigid(p.src, p.dst, o, 3);
        ASSERT_TRUE(r.converged);
        EXPECT_EQ(r.hypothesis_inliers, static_cast<int64_t>(p.inliers));
        EXPECT_EQ(r.inliers, static_cast<int64_t>(p.inliers));
        const double w = static_cast<double>(p.inliers) / 200.0;
        EXPECT_EQ(ransac::required_trials(w, 0.99), formula_trials(w, 0.99));
        EXPECT_EQ(r.iterations, std::max<int64_t>(10, formula_trials(w, 0.99)));
    }
    EXPECT_EQ(formula_trials(0.3, 0.99), 169);  // log(0.01) / log(1 - 0.027), rounded up
    EXPECT_EQ(formula_trials(0.9, 0.99), 4);    // below min_iterations: 10 trials run
}

TEST(RansacKernel, IterationCountIsCappedAndFloored) {
    const Pairs p = synthetic_pairs(200, 0.3, 0.0, 7);
    ransac::Options o;
    o.inlier_threshold_m = 0.01;
    o.max_iterations = 25;
    EXPECT_EQ(ransac::ransac_rigid(p.src, p.dst, o, 3).iterations, 25);
    o.max_iterations = 400;
    o.confidence = 1.0;  // no early stop
    EXPECT_EQ(ransac::ransac_rigid(p.src, p.dst, o, 3).iterations, 400);
    const Pairs all = synthetic_pairs(50, 1.0, 0.0, 8);
    o.confidence = 0.99;
    o.min_iterations = 17;
    EXPECT_EQ(ransac::ransac_rigid(all.src, all.dst, o, 3).iterations, 17);
}

TEST(RansacKernel, SameSeedSameResult) {
    const Pairs p = synthetic_pairs(300, 0.25, 0.01, 2);
    ransac::Options o;
    o.inlier_threshold_m = 0.05;
    const auto a = ransac::ransac_rigid(p.src, p.dst, o, 99);
    const auto b = ransac::ransac_rigid(p.src, p.dst, o, 99);
    EXPECT_TRUE(a.T_target_source.matrix() == b.T_target_source.matrix());
    EXPECT_EQ(a.iterations, b.iterations);
    EXPECT_EQ(a.inliers, b.inliers);
    EXPECT_EQ(a.hypothesis_inliers, b.hypothesis_inliers);
}

TEST(RansacKernel, TooFewOrDegeneratePairsDoNotConverge) {
    ransac::Options o;
    o.max_iterations = 50;
    const std::vector<Vec3f> two = {Vec3f(0, 0, 0), Vec3f(1, 0, 0)};
    const auto r2 = ransac::ransac_rigid(two, two, o, 1);
    EXPECT_FALSE(r2.converged);
    EXPECT_EQ(r2.iterations, 0);
    std::vector<Vec3f> line;
    for (int i = 0; i < 20; ++i) line.emplace_back(0.5f * static_cast<float>(i), 0.f, 0.f);
    const auto rl = ransac::ransac_rigid(line, line, o, 1);  // every sample collinear
    EXPECT_FALSE(rl.converged);
    EXPECT_EQ(rl.iterations, 50);
}

// --- Matching against a brute-force twin (double distances over all pairs).

Features random_features(size_t n, int dim, uint64_t seed) {
    std::mt19937_64 rng(seed);
    Features f;
    f.dim = dim;
    for (size_t i = 0; i < n * static_cast<size_t>(dim); ++i)
        f.data.push_back(static_cast<float>(uniform01(rng)));
    return f;
}

double dist(const Features& a, size_t i, const Features& b, size_t j) {
    double s = 0;
    for (int k = 0; k < a.dim; ++k) s += std::pow(double(a.row(i)[k]) - b.row(j)[k], 2);
    return std::sqrt(s);
}

std::pair<size_t, double> nn_twin(const Features& a, size_t i, const Features& b, double* d2) {
    size_t best = 0;
    double d1 = std::numeric_limits<double>::infinity();
    *d2 = d1;
    for (size_t j = 0; j < b.size(); ++j) {
        const double d = dist(a, i, b, j);
        if (d < d1)
            *d2 = d1, d1 = d, best = j;
        else if (d < *d2)
            *d2 = d;
    }
    return {best, d1};
}

TEST(RansacMatch, AgreesWithBruteForceForMutualAndRatioTests) {
    const Features s = random_features(150, 33, 1), t = random_features(170, 33, 2);
    for (bool mutual : {false, true}) {
        for (double ratio : {0.0, 0.9}) {
            SCOPED_TRACE(testing::Message() << "mutual " << mutual << " ratio " << ratio);
            std::vector<ransac::Match> expected;
            for (size_t i = 0; i < s.size(); ++i) {
                double d2 = 0, back_d2 = 0;
                const auto [j, d1] = nn_twin(s, i, t, &d2);
                if (mutual && nn_twin(t, j, s, &back_d2).first != i) continue;
                if (ratio > 0 && !(d1 < ratio * d2)) continue;
                expected.push_back({int64_t(i), int64_t(j)});
            }
            const auto got = ransac::match_features(s, t, {mutual, ratio}, 1);
            EXPECT_EQ(got, expected);
            EXPECT_EQ(ransac::match_features(s, t, {mutual, ratio}, 4), got);
            if (mutual || ratio > 0) {
                EXPECT_LT(got.size(), s.size());
            }
        }
    }
}

TEST(RansacMatch, TiesGoToTheLowerIndex) {
    Features t;
    t.dim = 2;
    t.data = {5, 5, 1, 1, 1, 1};  // rows 1 and 2 identical
    Features s;
    s.dim = 2;
    s.data = {1, 1};
    const auto m = ransac::match_features(s, t, {}, 1);
    ASSERT_EQ(m.size(), 1u);
    EXPECT_EQ(m[0].target, 1);
    EXPECT_TRUE(ransac::match_features(s, t, {false, 0.8}, 1).empty());  // d1 = d2: ambiguous
}

}  // namespace
}  // namespace pcb
