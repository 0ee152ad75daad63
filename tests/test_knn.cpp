// The k-d tree against brute force over sizes, k and thread counts (nanoflann's own habit).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "core/knn.hpp"
#include "core/nn_grid.hpp"
#include "core/random.hpp"

namespace pcb {
namespace {

std::vector<Vec3f> random_points(size_t n, uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::vector<Vec3f> pts(n);
    for (auto& p : pts)
        p = Vec3f(static_cast<float>(uniform01(rng)), static_cast<float>(uniform01(rng)),
                  static_cast<float>(uniform01(rng) * 0.1));
    return pts;
}

double brute_nearest(const std::vector<Vec3f>& pts, const Vec3f& q) {
    double best = 1e300;
    for (const auto& p : pts) best = std::min(best, (p.cast<double>() - q.cast<double>()).norm());
    return best;
}

class KnnSizes : public ::testing::TestWithParam<size_t> {};

TEST_P(KnnSizes, NearestDistanceMatchesBruteForce) {
    const auto target = random_points(GetParam(), 1);
    const auto queries = random_points(300, 2);
    const KdTree tree(target);
    const auto d = nn_distances(queries, tree, 1);
    for (size_t i = 0; i < queries.size(); ++i)
        ASSERT_NEAR(d[i], brute_nearest(target, queries[i]), 1e-6) << "query " << i;
}

TEST_P(KnnSizes, KnnMatchesSortedBruteForce) {
    const auto target = random_points(GetParam(), 3);
    const KdTree tree(target);
    const Vec3f q(0.3f, 0.6f, 0.05f);
    for (size_t k : {size_t{1}, size_t{5}, size_t{17}}) {
        std::vector<double> brute;
        for (const auto& p : target) brute.push_back((p - q).cast<double>().norm());
        std::sort(brute.begin(), brute.end());
        const auto idx = tree.knn(q, k);
        ASSERT_EQ(idx.size(), std::min(k, target.size()));
        for (size_t j = 0; j < idx.size(); ++j)
            EXPECT_NEAR((target[idx[j]] - q).cast<double>().norm(), brute[j], 1e-6);
    }
}

INSTANTIATE_TEST_SUITE_P(Sizes, KnnSizes, ::testing::Values(1, 2, 10, 1000, 20000));

TEST(Knn, ThreadCountDoesNotChangeDistances) {
    const auto target = random_points(5000, 4);
    const auto queries = random_points(20000, 5);
    const KdTree tree(target);
    EXPECT_EQ(nn_distances(queries, tree, 1), nn_distances(queries, tree, 3));
}

// two_way_nn_distances (uniform grids) against the k-d tree path it must equal bit for bit, and
// against brute force: exact double nearest distances up to float ranking (the tree ranks by float
// squared distance), on clouds that exercise its paths: surface-like sheets, duplicates, exact
// lattice ties (answered by the tree path), far queries (brute-force scans), outliers stretching
// the box, tiny and degenerate sets.
bool bitwise_equal(const std::vector<double>& a, const std::vector<double>& b) {
    return a.size() == b.size() &&
           (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0);
}

void expect_grid_equals_tree(const std::vector<Vec3f>& p, const std::vector<Vec3f>& g,
                             bool check_brute = true) {
    for (const int threads : {1, 2, 3}) {
        SCOPED_TRACE(threads);
        const KdTree pt(p), gt(g);
        const auto want_pg = nn_distances(p, gt, threads, &pt);
        const auto want_gp = nn_distances(g, pt, threads, &gt);
        std::vector<double> pg, gp;
        two_way_nn_distances(p, g, threads, pg, gp);
        EXPECT_TRUE(bitwise_equal(pg, want_pg));
        EXPECT_TRUE(bitwise_equal(gp, want_gp));
        if (!check_brute || threads != 1) continue;
        for (size_t i = 0; i < p.size(); i += 1 + p.size() / 500) {
            const double b = brute_nearest(g, p[i]);
            ASSERT_NEAR(pg[i], b, 1e-6 * b + 1e-12) << "p " << i;
        }
        for (size_t i = 0; i < g.size(); i += 1 + g.size() / 500) {
            const double b = brute_nearest(p, g[i]);
            ASSERT_NEAR(gp[i], b, 1e-6 * b + 1e-12) << "g " << i;
        }
    }
}

// n points on a wavy sheet z = 0.1 sin(6x) cos(4y) over [0, 1]^2.
std::vector<Vec3f> sheet(size_t n, uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::vector<Vec3f> pts(n);
    for (auto& p : pts) {
        const double x = uniform01(rng), y = uniform01(rng);
        p = Vec3f(static_cast<float>(x), static_cast<float>(y),
                  static_cast<float>(0.1 * std::sin(6 * x) * std::cos(4 * y)));
    }
    return pts;
}

TEST(TwoWayGrid, EqualsTreePathOnSheetsAndVolumes) {
    expect_grid_equals_tree(sheet(30000, 1), sheet(20000, 2));
    expect_grid_equals_tree(random_points(20000, 3), random_points(5000, 4));
    expect_grid_equals_tree(random_points(1, 5), random_points(7, 6));
    expect_grid_equals_tree(random_points(3, 7), random_points(1, 8));
}

TEST(TwoWayGrid, EqualsTreePathOnLatticeTiesAndDuplicates) {
    // Integer lattice against the cell centres and the midpoints of edges: every query is tied
    // (several lattice points at one distance), so the tree path answers each one.
    std::vector<Vec3f> lattice, centres;
    for (int i = 0; i < 20; ++i)
        for (int j = 0; j < 20; ++j)
            for (int k = 0; k < 3; ++k) {
                lattice.emplace_back(0.1f * i, 0.1f * j, 0.1f * k);
                centres.emplace_back(0.1f * i + 0.05f, 0.1f * j + 0.05f, 0.1f * k + 0.05f);
                centres.emplace_back(0.1f * i + 0.05f, 0.1f * j, 0.1f * k);
            }
    expect_grid_equals_tree(centres, lattice);
    // Every point four times (duplicates are not ties: same coordinates, same distance).
    std::vector<Vec3f> dup;
    for (const auto& q : sheet(3000, 9))
        for (int c = 0; c < 4; ++c) dup.push_back(q);
    expect_grid_equals_tree(dup, sheet(4000, 10));
    expect_grid_equals_tree(dup, dup);
    // All points at one spot.
    expect_grid_equals_tree(std::vector<Vec3f>(50, Vec3f(1, 2, 3)),
                            std::vector<Vec3f>(30, Vec3f(1, 2, 3.5f)));
}

TEST(TwoWayGrid, EqualsTreePathWithFarQueriesAndOutliers) {
    auto near = sheet(20000, 11);
    auto far = sheet(100, 12);
    for (auto& q : far) q += Vec3f(0.f, 0.f, 3.f);  // every search box spans too many rows
    expect_grid_equals_tree(far, near);
    // A few outliers stretch the box a thousandfold: big cells, sparse regions.
    auto stretched = sheet(20000, 13);
    stretched.emplace_back(1000.f, -800.f, 500.f);
    stretched.emplace_back(-900.f, 700.f, -600.f);
    expect_grid_equals_tree(sheet(10000, 14), stretched);
    // Most queries far away (brute force would cost too much): the direction goes to the tree
    // path whole.
    auto mostly_far = sheet(5000, 15);
    for (size_t i = 0; i < mostly_far.size(); i += 2) mostly_far[i] *= 40.f;
    expect_grid_equals_tree(mostly_far, sheet(5000, 16));
    // Every query a little above the sheet: boxes of ~250 rows each, over the work budget.
    auto above = sheet(20000, 19);
    for (auto& q : above) q.z() += 0.25f;
    expect_grid_equals_tree(above, sheet(20000, 20), false);
}

TEST(TwoWayGrid, HugeCoordinatesTakeTheTreePath) {
    auto p = sheet(2000, 17), g = sheet(2000, 18);
    p[5] = Vec3f(1e30f, 0.f, 0.f);
    const KdTree pt(p), gt(g);
    std::vector<double> pg, gp;
    two_way_nn_distances(p, g, 2, pg, gp);
    EXPECT_TRUE(bitwise_equal(pg, nn_distances(p, gt, 2, &pt)));
    EXPECT_TRUE(bitwise_equal(gp, nn_distances(g, pt, 2, &gt)));
}

}  // namespace
}  // namespace pcb
