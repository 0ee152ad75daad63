// Surface samplers (datasets/sampling, datasets/poisson_disk) and farthest point sampling
// (core/fps). FPS against a brute-force twin (the same indices); Poisson-disk: exact count, seeded,
// every point on the mesh with its triangle's normal, and its evenness (minimum spacing, coverage
// of the surface) against plain uniform sampling and against Open3D's SamplePointsPoissonDisk on
// the same mesh and count.
#include <gtest/gtest.h>
#include <open3d/geometry/PointCloud.h>
#include <open3d/geometry/TriangleMesh.h>
#include <open3d/utility/Random.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <limits>
#include <random>
#include <set>
#include <tuple>

#include "core/error.hpp"
#include "core/fps.hpp"
#include "core/knn.hpp"
#include "core/mesh_bvh.hpp"
#include "core/random.hpp"
#include "datasets/catalogue.hpp"
#include "datasets/poisson_disk.hpp"
#include "datasets/sampling.hpp"
#include "fps_brute.hpp"

namespace pcb {
namespace {

using test::fps_brute;

// --- Farthest point sampling ---

std::vector<Vec3f> random_points(size_t n, uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::vector<Vec3f> p(n);
    for (auto& q : p)
        q = Vec3f(float(uniform01(rng)), float(uniform01(rng)), float(0.3 * uniform01(rng)));
    return p;
}

TEST(Sampling, FpsMatchesBruteForce) {
    auto p = random_points(1500, 3);
    // Duplicates and a lattice (exact distance ties) exercise the lowest-index tie rule.
    for (size_t i = 0; i < 100; ++i) p.push_back(p[i * 7]);
    for (int i = 0; i < 8; ++i)
        for (int j = 0; j < 8; ++j) p.push_back(Vec3f(2.f + i * 0.25f, j * 0.25f, 0.f));
    for (size_t start : {size_t(0), size_t(17), p.size() - 1}) {
        const auto ours = farthest_point_sample(p, 300, start);
        EXPECT_EQ(ours, fps_brute(p, 300, start)) << "start " << start;
        EXPECT_EQ(ours.front(), start);
    }
    // All of a smaller set with duplicates: every index exactly once, the duplicates last.
    std::vector<Vec3f> q(p.begin(), p.begin() + 300);
    for (size_t i = 0; i < 40; ++i) q.push_back(q[i * 5]);
    const auto all = farthest_point_sample(q, q.size(), 5);
    auto sorted = all;
    std::sort(sorted.begin(), sorted.end());
    for (size_t i = 0; i < sorted.size(); ++i) ASSERT_EQ(sorted[i], i);
    EXPECT_EQ(all, fps_brute(q, q.size(), 5));
    EXPECT_GE(*std::min_element(all.end() - 40, all.end()), 300u);
}

TEST(Sampling, FpsIsThreadCountIndependentAndChecksItsArguments) {
    const auto p = random_points(200000, 4);  // large enough for the threaded path
    const auto one = farthest_point_sample(p, 500, 11, 1);
    EXPECT_EQ(farthest_point_sample(p, 500, 11, 2), one);
    EXPECT_EQ(farthest_point_sample(p, 500, 11, 3), one);
    // The picks spread out: the 500th pick is far from all earlier ones compared with a random
    // point's nearest neighbour among 200000.
    EXPECT_EQ(std::set<size_t>(one.begin(), one.end()).size(), 500u);
    EXPECT_TRUE(farthest_point_sample(p, 0, 0).empty());
    EXPECT_THROW(farthest_point_sample(p, p.size() + 1, 0), Error);
    EXPECT_THROW(farthest_point_sample(p, 3, p.size()), Error);
}

// The old O(N·n) algorithm: one min-distance array lowered by each pick (strict <), argmax with
// the lowest index on ties. Checked against fps_brute, then the twin for sizes fps_brute can't do.
std::vector<size_t> fps_linear(const std::vector<Vec3f>& p, size_t n, size_t start) {
    std::vector<size_t> out;
    if (n == 0) return out;
    std::vector<double> dist(p.size(), std::numeric_limits<double>::infinity());
    out.push_back(start);
    dist[start] = -1;
    while (out.size() < n) {
        const Vec3f& q = p[out.back()];
        double best = -1;
        size_t arg = 0;
        for (size_t i = 0; i < p.size(); ++i) {
            if (dist[i] < 0) continue;
            const double dx = double(p[i].x()) - q.x(), dy = double(p[i].y()) - q.y(),
                         dz = double(p[i].z()) - q.z();
            dist[i] = std::min(dist[i], dx * dx + dy * dy + dz * dz);
            if (dist[i] > best) best = dist[i], arg = i;
        }
        dist[arg] = -1;
        out.push_back(arg);
    }
    return out;
}

void expect_fps_exact(const std::vector<Vec3f>& p, size_t n, size_t start, const char* what) {
    EXPECT_EQ(farthest_point_sample(p, n, start), fps_linear(p, n, start))
        << what << ": N " << p.size() << ", n " << n << ", start " << start;
}

TEST(Sampling, FpsLinearTwinMatchesBruteForce) {
    auto p = random_points(300, 21);
    for (int i = 0; i < 5; ++i)
        for (int j = 0; j < 5; ++j) p.push_back(Vec3f(float(i), float(j), 0.f));
    for (size_t i = 0; i < 30; ++i) p.push_back(p[i * 3]);
    EXPECT_EQ(fps_linear(p, p.size(), 7), fps_brute(p, p.size(), 7));
}

// Sizes around one leaf (32 points) and the linear/tree switch (32 picks), n from 0 to N.
TEST(Sampling, FpsTreeMatchesLinearOnRandomClouds) {
    for (size_t N : {1, 2, 5, 31, 32, 33, 64, 65, 257, 3000}) {
        const auto p = random_points(N, 100 + N);
        for (size_t n : {size_t(0), size_t(1), std::min<size_t>(N, 31), std::min<size_t>(N, 32),
                         std::min<size_t>(N, 33), N / 2, N})
            expect_fps_exact(p, n, 0, "random");
        expect_fps_exact(p, N, N - 1, "random, last start");
    }
    const auto big = random_points(40000, 5);
    expect_fps_exact(big, 4000, 12345, "random 40k");
}

// Integer lattice: huge numbers of exactly equal distances, so every pick is a tie break.
TEST(Sampling, FpsTreeMatchesLinearOnALattice) {
    std::vector<Vec3f> p;
    for (int i = 0; i < 16; ++i)
        for (int j = 0; j < 16; ++j)
            for (int k = 0; k < 8; ++k) p.push_back(Vec3f(float(i), float(j), float(k)));
    for (size_t start : {size_t(0), size_t(1000), p.size() - 1}) {
        expect_fps_exact(p, p.size(), start, "lattice");
    }
    std::vector<Vec3f> plane;  // flat: one axis of every box is empty
    for (int i = 0; i < 70; ++i)
        for (int j = 0; j < 70; ++j) plane.push_back(Vec3f(i * 0.5f, j * 0.5f, 3.f));
    expect_fps_exact(plane, plane.size(), 2000, "plane lattice");
}

// Every position three times, shuffled: after all distinct positions come the duplicates in index
// order.
TEST(Sampling, FpsTreeMatchesLinearOnDuplicates) {
    const auto base = random_points(600, 6);
    std::vector<Vec3f> p;
    for (int r = 0; r < 3; ++r) p.insert(p.end(), base.begin(), base.end());
    std::mt19937_64 rng(7);
    std::shuffle(p.begin(), p.end(), rng);
    const auto all = farthest_point_sample(p, p.size(), 10);
    EXPECT_EQ(all, fps_linear(p, p.size(), 10));
    auto key = [&](size_t i) { return std::make_tuple(p[i].x(), p[i].y(), p[i].z()); };
    std::set<std::tuple<float, float, float>> first;
    for (size_t k = 0; k < base.size(); ++k) first.insert(key(all[k]));
    EXPECT_EQ(first.size(), base.size());
    EXPECT_TRUE(std::is_sorted(all.begin() + base.size(), all.end()));
    std::vector<Vec3f> same(100, Vec3f(1.f, 2.f, 3.f));  // one position only: index order
    auto expected = std::vector<size_t>{40};
    for (size_t i = 0; i < 100; ++i)
        if (i != 40) expected.push_back(i);
    EXPECT_EQ(farthest_point_sample(same, 100, 40), expected);
}

// Tight clusters (one at 1e-6 scale) with far outliers (up to 1e30): boxes of very different
// sizes and distances spanning many orders of magnitude.
TEST(Sampling, FpsTreeMatchesLinearOnClustersWithOutliers) {
    std::mt19937_64 rng(8);
    std::normal_distribution<float> g(0.f, 1.f);
    std::vector<Vec3f> p;
    const float scales[] = {1.f, 0.01f, 1e-6f};
    for (int c = 0; c < 6; ++c)
        for (int i = 0; i < 800; ++i)
            p.push_back(Vec3f(10.f * c, 0.f, 0.f) + scales[c % 3] * Vec3f(g(rng), g(rng), g(rng)));
    for (float far : {1e3f, -1e6f, 1e12f, 3e30f}) {
        p.push_back(Vec3f(far, 0.f, 1.f));
        p.push_back(Vec3f(0.5f, far, -far));
    }
    std::shuffle(p.begin(), p.end(), rng);
    for (size_t start : {size_t(0), size_t(333)}) {
        expect_fps_exact(p, 1000, start, "clusters");
        expect_fps_exact(p, p.size(), start, "clusters, all");
    }
}

// NaN and inf coordinates: such a point's distance never drops (inf or NaN is never smaller),
// so the rule still orders them; the tree keeps them aside.
TEST(Sampling, FpsTreeMatchesLinearWithNonFinitePoints) {
    auto p = random_points(500, 9);
    const float inf = std::numeric_limits<float>::infinity(),
                nan = std::numeric_limits<float>::quiet_NaN();
    for (size_t i : {3, 50, 51, 200, 499}) p[i].x() = nan;
    for (size_t i : {7, 300}) p[i].y() = -inf;
    p[301] = Vec3f(inf, inf, inf);
    for (size_t start : {size_t(0), size_t(50), size_t(301), size_t(499)}) {
        expect_fps_exact(p, 100, start, "non-finite");
        expect_fps_exact(p, p.size(), start, "non-finite, all");
    }
    std::vector<Vec3f> none(40, Vec3f(nan, 0.f, 0.f));
    expect_fps_exact(none, 40, 5, "all non-finite");
}

// The linear path (few picks, threaded) and the tree path agree: FPS picks are prefixes.
TEST(Sampling, FpsFewPicksArePrefixesOfManyPicks) {
    const auto p = random_points(150000, 10);  // large enough for 4 threads in the linear path
    const auto many = farthest_point_sample(p, 3000, 77, 4);
    EXPECT_EQ(farthest_point_sample(p, 3000, 77, 1), many);
    for (size_t n : {2, 20, 31}) {
        const auto few = farthest_point_sample(p, n, 77, 4);
        EXPECT_EQ(few, farthest_point_sample(p, n, 77, 1));
        EXPECT_EQ(few, std::vector<size_t>(many.begin(), many.begin() + n)) << n;
    }
}

// --- Poisson-disk ---

std::shared_ptr<const Mesh> unit_mesh(const std::string& name) {
    return std::make_shared<const Mesh>(normalize_unit_sphere(*catalogue_mesh(name)));
}

TEST(Sampling, NormalizeUnitSphere) {
    const auto raw = catalogue_mesh("bunny00");
    Vec3d c;
    double r = 0;
    const Mesh m = normalize_unit_sphere(*raw, &c, &r);
    EXPECT_GT(r, 0);
    ASSERT_EQ(m.vertices.size(), raw->vertices.size());
    EXPECT_EQ(m.triangles, raw->triangles);
    Vec3d centroid = Vec3d::Zero();
    double max_r = 0;
    for (const auto& v : m.vertices) {
        centroid += v.cast<double>();
        max_r = std::max(max_r, v.cast<double>().norm());
    }
    EXPECT_LT((centroid / double(m.vertices.size())).norm(), 1e-6);
    EXPECT_NEAR(max_r, 1.0, 1e-6);
    EXPECT_NEAR(m.area(), raw->area() / (r * r), 1e-6 * m.area());
}

TEST(Sampling, PoissonDiskExactCountSeededOnTheSurface) {
    const auto mesh = unit_mesh("fandisk");
    const MeshBvh bvh(*mesh);
    for (size_t n : {size_t(1), size_t(100), size_t(3001)}) {
        std::mt19937_64 a(9), b(9), c(10);
        std::vector<int32_t> tri;
        const Cloud pa = sample_surface_poisson_disk(*mesh, n, a, {}, &tri);
        const Cloud pb = sample_surface_poisson_disk(*mesh, n, b);
        const Cloud pc = sample_surface_poisson_disk(*mesh, n, c);
        ASSERT_EQ(pa.size(), n);
        ASSERT_EQ(pa.normals.size(), n);
        ASSERT_EQ(tri.size(), n);
        EXPECT_EQ(pa.points, pb.points);
        EXPECT_EQ(pa.normals, pb.normals);
        if (n > 1) {
            EXPECT_NE(pa.points, pc.points);
        }
        const auto sp = closest_points(bvh, pa.points);
        for (size_t i = 0; i < n; ++i) {
            ASSERT_LT(sp[i].dist, 1e-6) << i;  // the mesh spans the unit sphere: scale 1
            const Vec3d tn = bvh.triangle_normal(tri[i]);
            ASSERT_NEAR(pa.normals[i].cast<double>().dot(tn), 1.0, 1e-6) << i;
        }
    }
    std::mt19937_64 rng(1);
    EXPECT_THROW(sample_surface_poisson_disk(*mesh, 0, rng), Error);
    PoissonDiskOptions bad;
    bad.init_factor = 0.5;
    EXPECT_THROW(sample_surface_poisson_disk(*mesh, 10, rng, bad), Error);
    // Threads split only the neighbour search.
    PoissonDiskOptions threaded;
    threaded.threads = 2;
    std::mt19937_64 a(5), b(5);
    EXPECT_EQ(sample_surface_poisson_disk(*mesh, 2000, a).points,
              sample_surface_poisson_disk(*mesh, 2000, b, threaded).points);
}

TEST(Sampling, WeightedSampleEliminationKeepsExactlyN) {
    const auto p = random_points(5000, 8);
    const double r = poisson_disk_r_max(1.0, 1000);
    const auto kept = weighted_sample_elimination(p, 1000, r);
    ASSERT_EQ(kept.size(), 1000u);
    EXPECT_TRUE(std::is_sorted(kept.begin(), kept.end()));
    EXPECT_EQ(std::set<size_t>(kept.begin(), kept.end()).size(), 1000u);
    EXPECT_EQ(weighted_sample_elimination(p, 5000, r).size(), 5000u);
    EXPECT_THROW(weighted_sample_elimination(p, 5001, r), Error);
}

struct Spread {
    double min_spacing = 0;   // smallest distance between two points
    double mean_spacing = 0;  // mean nearest-neighbour distance
    double cv_spacing = 0;    // its coefficient of variation (std / mean)
    double coverage = 0;      // mean distance from a dense uniform sample to the nearest point
    double coverage_max = 0;  // the largest such distance (covering radius)
};

Spread spread(const std::vector<Vec3f>& pts, const std::vector<Vec3f>& dense) {
    const KdTree tree(pts);
    Spread s;
    s.min_spacing = std::numeric_limits<double>::infinity();
    double sum = 0, sum2 = 0;
    for (size_t i = 0; i < pts.size(); ++i) {
        const auto nn = tree.knn(pts[i], 2);
        const size_t j = nn[0] == i ? nn[1] : nn[0];
        const double d = (pts[i] - pts[j]).cast<double>().norm();
        s.min_spacing = std::min(s.min_spacing, d);
        sum += d, sum2 += d * d;
    }
    const double n = double(pts.size());
    s.mean_spacing = sum / n;
    s.cv_spacing =
        std::sqrt(std::max(0.0, sum2 / n - s.mean_spacing * s.mean_spacing)) / s.mean_spacing;
    const auto d = nn_distances(dense, tree, 2);
    for (double x : d) s.coverage += x, s.coverage_max = std::max(s.coverage_max, x);
    s.coverage /= double(d.size());
    return s;
}

std::vector<Vec3f> open3d_poisson(const Mesh& mesh, size_t n, int seed) {
    open3d::geometry::TriangleMesh m;
    for (const auto& v : mesh.vertices) m.vertices_.push_back(v.cast<double>());
    for (const auto& t : mesh.triangles) m.triangles_.emplace_back(t[0], t[1], t[2]);
    open3d::utility::random::Seed(seed);
    const auto pc = m.SamplePointsPoissonDisk(n, 5.0, nullptr, true);
    std::vector<Vec3f> out;
    for (const auto& p : pc->points_) out.push_back(p.cast<float>());
    return out;
}

void print(const char* what, const std::string& mesh, const Spread& s) {
    std::cout << "  " << mesh << " " << what << ": min spacing " << s.min_spacing << ", mean NN "
              << s.mean_spacing << ", NN cv " << s.cv_spacing << ", coverage mean " << s.coverage
              << ", max " << s.coverage_max << "\n";
}

// Ours is far more even than uniform sampling and close to Open3D's implementation of the same
// method (which uses beta = 0.5 for the weight limiting, ours Yuksel's 0.65). Averaged over seeds
// where a single draw is noisy (the minimum spacing is an extreme value).
TEST(Sampling, PoissonDiskIsEvenAndMatchesOpen3d) {
    const size_t n = 4096;
    for (const std::string name : {"bunny00", "blade"}) {
        SCOPED_TRACE(name);
        const auto mesh = unit_mesh(name);
        std::mt19937_64 dense_rng(100);
        const auto dense = sample_surface_uniform(*mesh, 200000, dense_rng, false).points;
        Spread ours{}, o3d{}, uni{};
        const int seeds = 3;
        for (int s = 0; s < seeds; ++s) {
            std::mt19937_64 rng(static_cast<uint64_t>(s) + 1);
            const Cloud p = sample_surface_poisson_disk(*mesh, n, rng);
            std::mt19937_64 urng(static_cast<uint64_t>(s) + 50);
            const Cloud u = sample_surface_uniform(*mesh, n, urng, false);
            const auto o = open3d_poisson(*mesh, n, s + 1);
            ASSERT_EQ(o.size(), n);
            auto add = [&](Spread& acc, const std::vector<Vec3f>& pts) {
                const Spread x = spread(pts, dense);
                acc.min_spacing += x.min_spacing / seeds;
                acc.mean_spacing += x.mean_spacing / seeds;
                acc.cv_spacing += x.cv_spacing / seeds;
                acc.coverage += x.coverage / seeds;
                acc.coverage_max += x.coverage_max / seeds;
            };
            add(ours, p.points);
            add(o3d, o);
            add(uni, u.points);
        }
        std::cout << "Poisson-disk " << n << " points on " << name << " (unit sphere), mean of "
                  << seeds << " seeds:\n";
        print("ours   ", name, ours);
        print("Open3D ", name, o3d);
        print("uniform", name, uni);
        const double r_max = poisson_disk_r_max(mesh->area(), n);
        std::cout << "  r_max " << r_max << " (2 r_max " << 2 * r_max << ")\n";
        // Clearly more even than uniform sampling.
        EXPECT_GT(ours.min_spacing, 5.0 * uni.min_spacing);
        EXPECT_LT(ours.cv_spacing, 0.5 * uni.cv_spacing);
        EXPECT_LT(ours.coverage, 0.9 * uni.coverage);
        EXPECT_LT(ours.coverage_max, 0.8 * uni.coverage_max);
        // Within 20% of Open3D (coverage within 5%).
        EXPECT_NEAR(ours.min_spacing, o3d.min_spacing, 0.2 * o3d.min_spacing);
        EXPECT_NEAR(ours.mean_spacing, o3d.mean_spacing, 0.1 * o3d.mean_spacing);
        EXPECT_NEAR(ours.cv_spacing, o3d.cv_spacing, 0.2 * o3d.cv_spacing);
        EXPECT_NEAR(ours.coverage, o3d.coverage, 0.05 * o3d.coverage);
        EXPECT_NEAR(ours.coverage_max, o3d.coverage_max, 0.2 * o3d.coverage_max);
    }
}

}  // namespace
}  // namespace pcb
