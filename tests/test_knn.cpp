// The k-d tree against brute force over sizes, k and thread counts (nanoflann's own habit).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>

#include "core/knn.hpp"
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

// With a tree over the queries, nn_distances reads them (and keeps answers) in the trees' sorted
// order: bitwise the values of the path that sorts the queries itself, and brute force's.
TEST(Knn, QueriesTreeGivesTheSameDistancesBitwise) {
    for (const size_t n : {size_t{1}, size_t{7}, size_t{3000}, size_t{40000}}) {
        const auto target = random_points(n, 11), queries = random_points(5000, 12);
        const KdTree tree(target), qtree(queries);
        for (const int threads : {1, 2, 3}) {
            const auto plain = nn_distances(queries, tree, threads);
            const auto with = nn_distances(queries, tree, threads, &qtree);
            ASSERT_EQ(plain.size(), with.size());
            EXPECT_EQ(0, std::memcmp(plain.data(), with.data(), plain.size() * sizeof(double)))
                << n << " points, " << threads << " threads";
            for (size_t i = 0; i < queries.size(); i += 97)
                ASSERT_NEAR(with[i], brute_nearest(target, queries[i]), 1e-6) << "query " << i;
        }
    }
    // Duplicates and exact ties (a lattice against its cell centres).
    std::vector<Vec3f> lattice, centres;
    for (int i = 0; i < 12; ++i)
        for (int j = 0; j < 12; ++j)
            for (int k = 0; k < 3; ++k) {
                lattice.emplace_back(0.1f * i, 0.1f * j, 0.1f * k);
                lattice.emplace_back(0.1f * i, 0.1f * j, 0.1f * k);
                centres.emplace_back(0.1f * i + 0.05f, 0.1f * j + 0.05f, 0.1f * k + 0.05f);
            }
    const KdTree lt(lattice), ct(centres);
    for (const int threads : {1, 3}) {
        const auto plain = nn_distances(centres, lt, threads);
        const auto with = nn_distances(centres, lt, threads, &ct);
        EXPECT_EQ(0, std::memcmp(plain.data(), with.data(), plain.size() * sizeof(double)));
    }
}

TEST(Knn, ThreadCountDoesNotChangeDistances) {
    const auto target = random_points(5000, 4);
    const auto queries = random_points(20000, 5);
    const KdTree tree(target);
    EXPECT_EQ(nn_distances(queries, tree, 1), nn_distances(queries, tree, 3));
}

}  // namespace
}  // namespace pcb
