// The nearest-neighbour grid (kernels/common/nn_grid.hpp) against brute force (every target point,
// double distances): random clouds, a surface sample, queries outside the target's box and far
// away, duplicates, one target point, a flat (2-D) target, non-finite points; thread independence;
// the k-d tree path (core/knn.hpp nn_distances) on a million-point-like case.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include "core/error.hpp"
#include "core/knn.hpp"
#include "kernels/common/nn_grid.hpp"

namespace pcb {
namespace {

std::vector<double> brute(const std::vector<Vec3f>& q, const std::vector<Vec3f>& t) {
    std::vector<double> out(q.size(), std::numeric_limits<double>::quiet_NaN());
    for (size_t i = 0; i < q.size(); ++i) {
        if (!q[i].allFinite()) continue;
        double best = std::numeric_limits<double>::infinity();
        for (const auto& p : t) {
            if (!p.allFinite()) continue;
            const double dx = double(p.x()) - q[i].x(), dy = double(p.y()) - q[i].y(),
                         dz = double(p.z()) - q[i].z();
            best = std::min(best, dx * dx + dy * dy + dz * dz);  // the grid's sum order
        }
        out[i] = std::sqrt(best);
    }
    return out;
}

std::vector<Vec3f> random_points(size_t n, uint64_t seed, float scale = 1.f) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<float> u(-scale, scale);
    std::vector<Vec3f> p(n);
    for (auto& x : p) x = Vec3f(u(rng), u(rng), u(rng));
    return p;
}

// Points on a unit sphere (a surface: most cells of its box empty).
std::vector<Vec3f> sphere(size_t n, uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<float> g;
    std::vector<Vec3f> p(n);
    for (auto& x : p) x = Vec3f(g(rng), g(rng), g(rng)).normalized();
    return p;
}

void expect_exact(const std::vector<Vec3f>& q, const std::vector<Vec3f>& t, const char* what) {
    const NnGrid grid(t);
    const std::vector<double> ours = grid.distances(q, 1), ref = brute(q, t);
    ASSERT_EQ(ours.size(), ref.size());
    for (size_t i = 0; i < q.size(); ++i) {
        if (std::isnan(ref[i])) {
            EXPECT_TRUE(std::isnan(ours[i])) << what << " " << i;
            continue;
        }
        // The same minimum of the same double distances: equal, not merely close.
        EXPECT_EQ(ours[i], ref[i]) << what << " query " << i;
    }
    const std::vector<double> three = grid.distances(q, 3);  // threads change nothing
    for (size_t i = 0; i < q.size(); ++i)
        EXPECT_TRUE(three[i] == ours[i] || (std::isnan(three[i]) && std::isnan(ours[i]))) << what;
}

TEST(NnGrid, ExactOnRandomCloudsAndASurface) {
    expect_exact(random_points(3000, 1), random_points(2000, 2), "cube vs cube");
    expect_exact(sphere(3000, 3), sphere(4000, 4), "sphere vs sphere");
    expect_exact(random_points(500, 5, 3.f), sphere(3000, 6), "wide cube vs sphere");
}

TEST(NnGrid, QueriesFarOutsideTheTargetAndDegenerateTargets) {
    std::vector<Vec3f> q = random_points(200, 7, 50.f);  // mostly far outside the sphere's box
    q.push_back(Vec3f(1e6f, -1e6f, 3e5f));
    q.push_back(Vec3f(NAN, 0, 0));
    expect_exact(q, sphere(2000, 8), "far queries");
    expect_exact(q, {Vec3f(1, 2, 3)}, "one target point");
    std::vector<Vec3f> same(100, Vec3f(0.5f, 0.5f, 0.5f));
    expect_exact(q, same, "coincident targets");
    std::vector<Vec3f> flat = random_points(3000, 9);
    for (auto& p : flat) p.z() = 0.25f;  // a plane: one layer of cells
    expect_exact(random_points(1000, 10), flat, "flat target");
    std::vector<Vec3f> with_nan = sphere(500, 11);
    with_nan[3] = Vec3f(NAN, NAN, NAN);
    with_nan[7] = Vec3f(INFINITY, 0, 0);
    expect_exact(random_points(300, 12), with_nan, "non-finite targets skipped");
    EXPECT_THROW(NnGrid({Vec3f(NAN, 0, 0)}), Error);
    EXPECT_THROW(NnGrid(std::vector<Vec3f>{}), Error);
}

// Review findings: a query far enough that the old finite padding (1e18) would have won; scales
// where float squared distances underflow to 0 (coordinates ~1e-25) or overflow to +inf (a
// query 2e19 away from a target whose rings 0-4 are empty, so the k-d tree path runs).
TEST(NnGrid, ExactAtExtremeMagnitudes) {
    expect_exact({Vec3f(1e18f, 1e18f, 1e18f), Vec3f(6e17f, 6e17f, 6e17f)}, {Vec3f(1, 2, 3)},
                 "one target, queries near the padding");
    for (size_t n : {3000u, 3001u, 3002u, 3003u})
        expect_exact({Vec3f(1e18f, 1e18f, 1e18f)}, random_points(n, n), "cube, query at 1e18");
    for (const float scale : {1e-25f, 1e-30f})
        expect_exact(random_points(2000, 7, scale), random_points(5000, 8, scale), "tiny cube");
    std::mt19937_64 rng(9);
    std::uniform_real_distribution<double> angle(0, 2 * M_PI), radius(2e13, 2.2e13);
    std::vector<Vec3f> annulus(3000);
    for (auto& p : annulus) {
        const double a = angle(rng), r = radius(rng);
        p = Vec3f(float(r * std::cos(a)), float(r * std::sin(a)), 0.f);
    }
    expect_exact({Vec3f(0, 0, 2e19f), Vec3f(0, 0, 1e19f), Vec3f(1e13f, 0, 0)}, annulus,
                 "annulus, queries overflowing float squared distances");
}

// Enough queries that distances() really splits them over threads (the cases above are below
// its 4096-per-thread grain), some of them far outliers that take the k-d tree path, whose tree
// the threads build on first need.
TEST(NnGrid, ThreadsChangeNothingOnManyQueriesWithFarOnes) {
    std::vector<Vec3f> q = random_points(20000, 11);
    for (const Vec3f& far : random_points(64, 12, 1e4f)) q.push_back(far);
    expect_exact(q, random_points(5000, 13), "20064 queries, 64 far");
}

// A dense blob and one far outlier (review finding: the cell edge was measured once, so the blob
// stayed in about one cell and every query scanned it all: 21 s for 200k x 200k). Exact, and the
// time printed (not asserted).
TEST(NnGrid, DenseBlobWithOneFarOutlier) {
    std::vector<Vec3f> t = random_points(20000, 21, 0.005f);
    t.push_back(Vec3f(1000, 0, 0));
    const std::vector<Vec3f> q = random_points(2000, 22, 0.005f);
    const auto t0 = std::chrono::steady_clock::now();
    expect_exact(q, t, "blob + outlier");
    std::printf("blob + outlier: %.3f s (with the brute force)\n",
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
}

TEST(NnGrid, ClusteredTargetWithOutliers) {
    // A dense cluster and a few far points: the cell edge follows the cluster, far queries walk
    // many empty rings.
    std::vector<Vec3f> t = random_points(5000, 13, 0.01f);
    for (const auto& p : random_points(5, 14, 10.f)) t.push_back(p);
    std::vector<Vec3f> q = random_points(300, 15, 0.02f);
    for (const auto& p : random_points(50, 16, 12.f)) q.push_back(p);
    expect_exact(q, t, "cluster + outliers");
}

TEST(NnGrid, AgreesWithTheKdTreePath) {
    const std::vector<Vec3f> a = sphere(60000, 17), b = sphere(50000, 18);
    const KdTree tb(b);
    const std::vector<double> kd = nn_distances(a, tb, 2), grid = NnGrid(b).distances(a, 2);
    size_t equal = 0;
    for (size_t i = 0; i < a.size(); ++i) {
        // The k-d tree picks by float squared distance: a float tie may pick a neighbour that is
        // farther in double, never nearer.
        EXPECT_LE(grid[i], kd[i]) << i;
        EXPECT_NEAR(grid[i], kd[i], 1e-6 * kd[i] + 1e-12) << i;
        equal += grid[i] == kd[i];
    }
    EXPECT_GE(double(equal), 0.999 * double(a.size()));
}

}  // namespace
}  // namespace pcb
