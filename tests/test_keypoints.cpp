// Keypoint detectors (methods/keypoints): a cube's corners among harris3d's keypoints, iss (PCL)
// against iss_open3d, uniform against a brute-force twin, random by seed, sift3d on a
// structured depth scene; for every detector: source indices point at the reported positions,
// responses are finite, results do not depend on threads, errors name the method.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>
#include <set>

#include "core/error.hpp"
#include "core/random.hpp"
#include "core/registry.hpp"

namespace pcb {
namespace {

const std::vector<std::string> kDetectors = {"harris3d", "harris3d_pcl", "iss",    "iss_open3d",
                                             "random",   "sift3d",       "uniform"};

Keypoints run(const std::string& name, const json& params, const Cloud& in, int threads = 1,
              uint64_t seed = 7) {
    const MethodInfo* info = Registry::get().method(name);
    EXPECT_NE(info, nullptr) << name;
    Context ctx{seed, threads};
    return info->make_detector(resolve_params(info->params, params, name))->detect(in, ctx);
}

// n points uniform on the surface of an axis-aligned cube of edge `edge` with its min corner at
// `lo` (faces chosen uniformly).
Cloud cube_surface(size_t n, const Vec3f& lo, float edge, uint64_t seed) {
    std::mt19937_64 rng(seed);
    Cloud c;
    for (size_t i = 0; i < n; ++i) {
        const auto face = uniform_index(rng, 6);
        Vec3f p(static_cast<float>(uniform01(rng)), static_cast<float>(uniform01(rng)),
                static_cast<float>(uniform01(rng)));
        p[static_cast<int>(face % 3)] = face < 3 ? 0.f : 1.f;
        c.points.push_back(lo + edge * p);
    }
    return c;
}

// A depth scene for SIFT: a 2 x 2 m wall 3 m in front of the sensor with three boxes on it.
Cloud wall_with_boxes(uint64_t seed) {
    std::mt19937_64 rng(seed);
    Cloud c;
    for (int i = 0; i < 20000; ++i) {
        const float x = static_cast<float>(uniform01(rng) * 2 - 1),
                    y = static_cast<float>(uniform01(rng) * 2 - 1);
        float z = 3.f;
        for (const auto& [cx, cy, h] :
             {std::array<float, 3>{-0.5f, -0.4f, 0.3f}, std::array<float, 3>{0.4f, 0.3f, 0.2f},
              std::array<float, 3>{-0.2f, 0.6f, 0.4f}})
            if (std::abs(x - cx) < 0.2f && std::abs(y - cy) < 0.2f) z = 3.f - h;
        c.points.emplace_back(x, y, z);
    }
    return c;
}

// The conformance suite's cloud: two perpendicular 0.2 m planes, 400 points.
Cloud two_planes() {
    std::mt19937_64 rng(11);
    Cloud c;
    for (int i = 0; i < 400; ++i) {
        const float a = static_cast<float>(uniform01(rng) * 0.2),
                    b = static_cast<float>(uniform01(rng) * 0.2);
        c.points.push_back(i % 2 ? Vec3f(a, 0.f, b) : Vec3f(a, b, 0.f));
    }
    return c;
}

double nearest(const Vec3f& q, const std::vector<Vec3f>& points) {
    double best = std::numeric_limits<double>::infinity();
    for (const auto& p : points) best = std::min(best, static_cast<double>((p - q).norm()));
    return best;
}

bool same(const Keypoints& a, const Keypoints& b) {
    return a.points == b.points && a.source_index == b.source_index && a.response == b.response;
}

// Normals estimated over normal_radius_m blend across the edges, which pulls the response peak
// inwards by about half the radius: radius 0.05 m keeps every corner's keypoint within 0.05 m.
// (noble and lowe equal harris here: unit normals make tr C = 1.)
void finds_every_corner_of_a_cube(const char* method);

// Both harris3d (ours) and harris3d_pcl (PCL's).
TEST(HarrisKeypoints, FindsEveryCornerOfACube) {
    for (const char* method : {"harris3d", "harris3d_pcl"}) {
        SCOPED_TRACE(method);
        finds_every_corner_of_a_cube(method);
    }
}

void finds_every_corner_of_a_cube(const char* method) {
    const Vec3f lo(0.3f, -0.2f, 1.5f);
    const Cloud cube = cube_surface(20000, lo, 1.f, 3);
    for (const char* response : {"harris", "noble", "lowe", "tomasi"}) {
        SCOPED_TRACE(response);
        const Keypoints kp = run(
            method, {{"response", response}, {"radius_m", 0.05}, {"normal_radius_m", 0.05}}, cube);
        ASSERT_GE(kp.size(), 8u);
        for (int corner = 0; corner < 8; ++corner) {
            const Vec3f c = lo + Vec3f(corner & 1, (corner >> 1) & 1, (corner >> 2) & 1);
            EXPECT_LT(nearest(c, kp.points), 0.05) << "corner " << corner;
        }
        // The 8 largest responses are the corners, far above the rest (edges, noise).
        std::vector<float> r = kp.response;
        std::sort(r.begin(), r.end(), std::greater<float>());
        EXPECT_GT(r[7], 4.f * r[8]);
    }
    // With the cloud's exact normals the default radius localises the corners as well.
    Cloud with_normals = cube;
    for (const auto& p : cube.points) {
        const Vec3f q = p - lo;
        int axis = 0;
        for (int d = 1; d < 3; ++d)
            if (std::min(std::abs(q[d]), std::abs(q[d] - 1.f)) <
                std::min(std::abs(q[axis]), std::abs(q[axis] - 1.f)))
                axis = d;
        Vec3f n = Vec3f::Zero();
        n[axis] = q[axis] > 0.5f ? 1.f : -1.f;
        with_normals.normals.push_back(n);
    }
    const Keypoints kp = run(method, json::object(), with_normals);
    for (int corner = 0; corner < 8; ++corner)
        EXPECT_LT(nearest(lo + Vec3f(corner & 1, (corner >> 1) & 1, (corner >> 2) & 1), kp.points),
                  0.05);
}

TEST(HarrisKeypoints, RefineMovesCornersOffTheInputAndDropsTheIndex) {
    const Vec3f lo(0.f, 0.f, 2.f);
    const Cloud cube = cube_surface(20000, lo, 1.f, 5);
    const Keypoints kp = run("harris3d_pcl", {{"refine", true}}, cube);
    ASSERT_FALSE(kp.points.empty());
    for (const auto s : kp.source_index) EXPECT_EQ(s, -1);
    EXPECT_LT(nearest(lo, kp.points), 0.05);
    EXPECT_THROW(run("harris3d_pcl", {{"refine", true}, {"non_max_suppression", false}}, cube),
                 Error);
    EXPECT_THROW(run("harris3d", {{"refine", true}}, cube), ManifestError);  // PCL's only
}

TEST(IssKeypoints, PclAndOpen3dAgreeOnACube) {
    const Cloud cube = cube_surface(20000, Vec3f(-0.5f, -0.5f, 2.f), 1.f, 9);
    const Keypoints pcl_kp = run("iss", json::object(), cube);
    const Keypoints o3d_kp = run("iss_open3d", json::object(), cube);
    ASSERT_GE(pcl_kp.size(), 8u);
    ASSERT_GE(o3d_kp.size(), 8u);
    size_t near = 0;
    for (const auto& p : pcl_kp.points) near += nearest(p, o3d_kp.points) < 0.05;
    const double share = static_cast<double>(near) / static_cast<double>(pcl_kp.size());
    RecordProperty("iss_pcl_with_open3d_within_5cm", std::to_string(share));
    EXPECT_GT(share, 0.6) << pcl_kp.size() << " pcl vs " << o3d_kp.size() << " open3d keypoints";
    // The response is the saliency l3 of a salient point: positive.
    for (const auto r : pcl_kp.response) EXPECT_GT(r, 0.f);
    for (const auto r : o3d_kp.response) EXPECT_GT(r, 0.f);
}

// ISS from scratch: brute-force neighbourhoods (float squared distance below the float squared
// radius, as FLANN's radius search), the scatter matrix about the point summed in index order,
// PCL's eigenvalue tests and non-max suppression. Returns (index, l3) of the keypoints.
std::vector<std::pair<size_t, double>> iss_brute(const Cloud& c, double salient, double non_max,
                                                 double g21, double g32, size_t min_nn) {
    const size_t n = c.size();
    auto within = [&](size_t i, double r) {
        std::vector<size_t> out;
        const auto r2 = static_cast<float>(r * r);
        for (size_t j = 0; j < n; ++j)
            if ((c.points[j] - c.points[i]).squaredNorm() < r2) out.push_back(j);
        return out;
    };
    std::vector<double> sal(n, 0.0);
    for (size_t i = 0; i < n; ++i) {
        const auto nn = within(i, salient);
        if (nn.size() < min_nn) continue;
        Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
        const Vec3d p = c.points[i].cast<double>();
        for (const size_t j : nn) {
            const Vec3d d = c.points[j].cast<double>() - p;
            cov += d * d.transpose();
        }
        const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov, Eigen::EigenvaluesOnly);
        const double e1 = es.eigenvalues()[2], e2 = es.eigenvalues()[1], e3 = es.eigenvalues()[0];
        if (e3 >= 0.0 && e2 / e1 < g21 && e3 / e2 < g32) sal[i] = e3;
    }
    std::vector<std::pair<size_t, double>> kp;
    for (size_t i = 0; i < n; ++i) {
        if (!(sal[i] > 0.0)) continue;
        const auto nn = within(i, non_max);
        if (nn.size() < min_nn) continue;
        bool is_max = true;
        for (const size_t j : nn) is_max = is_max && !(sal[i] < sal[j]);
        if (is_max) kp.emplace_back(i, sal[i]);
    }
    return kp;
}

// A cube with 2 mm noise: flat faces (no keypoint), corners and edges (keypoints).
Cloud noisy_cube(size_t n, uint64_t seed) {
    Cloud c = cube_surface(n, Vec3f(-0.4f, 0.1f, 1.f), 0.8f, seed);
    std::mt19937_64 rng(seed + 1);
    for (auto& p : c.points)
        p += 0.002f * Vec3f(static_cast<float>(uniform01(rng) - 0.5),
                            static_cast<float>(uniform01(rng) - 0.5),
                            static_cast<float>(uniform01(rng) - 0.5));
    return c;
}

TEST(IssKeypoints, MatchesABruteForceIss) {
    const Cloud cube = noisy_cube(4000, 3);
    const json params = {{"salient_radius_m", 0.12},
                         {"non_max_radius_m", 0.08},
                         {"gamma_21", 0.9},
                         {"gamma_32", 0.9},
                         {"min_neighbors", 5}};
    const auto want = iss_brute(cube, 0.12, 0.08, 0.9, 0.9, 5);
    ASSERT_GE(want.size(), 8u);
    for (const int threads : {1, 2, 3}) {
        SCOPED_TRACE(threads);
        const Keypoints kp = run("iss", params, cube, threads);
        ASSERT_EQ(kp.size(), want.size());
        for (size_t k = 0; k < want.size(); ++k) {
            EXPECT_EQ(kp.source_index[k], static_cast<int64_t>(want[k].first));
            EXPECT_NEAR(kp.response[k], want[k].second, 1e-6 * want[k].second);
        }
    }
}

TEST(IssKeypoints, ThreadsGiveIdenticalKeypoints) {
    const Cloud cube = noisy_cube(30000, 5);
    const json params = {{"salient_radius_m", 0.05}, {"non_max_radius_m", 0.04}};
    const Keypoints one = run("iss", params, cube, 1);
    ASSERT_GE(one.size(), 8u);
    for (const int threads : {2, 3}) {
        const Keypoints k = run("iss", params, cube, threads);
        ASSERT_EQ(k.size(), one.size()) << threads;
        EXPECT_EQ(k.source_index, one.source_index) << threads;
        EXPECT_EQ(k.points, one.points) << threads;
        // Bitwise: float == on every response.
        EXPECT_EQ(k.response, one.response) << threads;
    }
}

TEST(IssKeypoints, Open3dAutoRadiiRun) {
    const Cloud cube = cube_surface(5000, Vec3f(0.f, 0.f, 1.f), 1.f, 2);
    const Keypoints kp = run("iss_open3d", {{"salient_radius_m", 0.0}}, cube);
    EXPECT_FALSE(kp.points.empty());
}

TEST(UniformKeypoints, MatchesBruteForce) {
    const Cloud cloud = cube_surface(3000, Vec3f(-0.37f, 0.11f, 0.5f), 0.8f, 4);
    const double leaf = 0.13;
    const Keypoints kp = run("uniform", {{"leaf_m", leaf}}, cloud);
    // Twin: group by cell, pick the point nearest the centroid (lowest index on ties).
    std::map<std::array<int64_t, 3>, std::vector<size_t>> cells;
    for (size_t i = 0; i < cloud.size(); ++i) {
        std::array<int64_t, 3> c{};
        for (int d = 0; d < 3; ++d)
            c[static_cast<size_t>(d)] = static_cast<int64_t>(std::floor(cloud.points[i][d] / leaf));
        cells[c].push_back(i);
    }
    std::map<int64_t, float> expected;
    for (const auto& [c, members] : cells) {
        Vec3d mean = Vec3d::Zero();
        for (const auto i : members) mean += cloud.points[i].cast<double>();
        mean /= static_cast<double>(members.size());
        size_t best = members[0];
        for (const auto i : members)
            if ((cloud.points[i].cast<double>() - mean).squaredNorm() <
                (cloud.points[best].cast<double>() - mean).squaredNorm())
                best = i;
        expected[static_cast<int64_t>(best)] = static_cast<float>(members.size());
    }
    ASSERT_EQ(kp.size(), expected.size());
    size_t j = 0;
    for (const auto& [index, count] : expected) {
        EXPECT_EQ(kp.source_index[j], index);
        EXPECT_EQ(kp.response[j], count);
        ++j;
    }
}

TEST(RandomKeypoints, DependsOnlyOnTheSeed) {
    const Cloud cloud = cube_surface(2000, Vec3f::Zero(), 1.f, 1);
    const Keypoints a = run("random", {{"count", 100}}, cloud, 1, 42);
    const Keypoints b = run("random", {{"count", 100}}, cloud, 2, 42);
    const Keypoints c = run("random", {{"count", 100}}, cloud, 1, 43);
    EXPECT_TRUE(same(a, b));
    EXPECT_FALSE(same(a, c));
    ASSERT_EQ(a.size(), 100u);
    EXPECT_EQ(std::set<int64_t>(a.source_index.begin(), a.source_index.end()).size(), 100u);
    for (const auto r : a.response) EXPECT_TRUE(r >= 0.f && r < 1.f);
    EXPECT_EQ(run("random", {{"count", 0}}, cloud).size(), cloud.size());
    EXPECT_EQ(run("random", {{"count", 5000}}, cloud).size(), cloud.size());
}

TEST(SiftKeypoints, FindsBoxEdgesAndIsDeterministic) {
    const Cloud scene = wall_with_boxes(8);
    const Keypoints a = run("sift3d", json::object(), scene);
    const Keypoints b = run("sift3d", json::object(), scene);
    EXPECT_TRUE(same(a, b));
    ASSERT_GT(a.size(), 4u);
    for (const auto r : a.response) EXPECT_GE(r, 0.001f * 0.999f);  // min_contrast_m
    // Depth jumps at the boxes (and the wall's border): most of the 16 strongest keypoints lie
    // within 0.35 m of a box centre, and every box has one.
    const std::array<std::array<float, 2>, 3> boxes = {
        {{-0.5f, -0.4f}, {0.4f, 0.3f}, {-0.2f, 0.6f}}};
    auto near = [](const Vec3f& p, const std::array<float, 2>& b) {
        return std::abs(p.x() - b[0]) < 0.35f && std::abs(p.y() - b[1]) < 0.35f;
    };
    std::vector<size_t> order(a.size());
    std::iota(order.begin(), order.end(), size_t{0});
    std::sort(order.begin(), order.end(),
              [&](size_t i, size_t j) { return a.response[i] > a.response[j]; });
    size_t strong_near_box = 0;
    for (size_t r = 0; r < 16 && r < order.size(); ++r)
        for (const auto& b : boxes)
            if (near(a.points[order[r]], b)) {
                ++strong_near_box;
                break;
            }
    EXPECT_GE(strong_near_box, 8u);
    for (const auto& b : boxes)
        EXPECT_TRUE(std::any_of(a.points.begin(), a.points.end(),
                                [&](const Vec3f& p) { return near(p, b); }));
    const Keypoints raw = run("sift3d", {{"snap_to_input", false}}, scene);
    ASSERT_FALSE(raw.points.empty());
    for (const auto s : raw.source_index) EXPECT_EQ(s, -1);
    EXPECT_GE(raw.size(), a.size());  // snapping only merges
}

TEST(Detectors, SourceIndicesPointAtTheKeypoints) {
    Cloud cube = cube_surface(6000, Vec3f(0.1f, 0.2f, 1.f), 0.6f, 6);
    const float nan = std::numeric_limits<float>::quiet_NaN();
    cube.points.insert(cube.points.begin() + 10, Vec3f(nan, 0.f, 0.f));  // skipped, not shifted
    for (const auto& name : kDetectors) {
        for (const Cloud& cloud : {cube, two_planes()}) {
            SCOPED_TRACE(name);
            const Keypoints kp = run(name, json::object(), cloud);
            ASSERT_EQ(kp.source_index.size(), kp.size());
            ASSERT_EQ(kp.response.size(), kp.size());
            for (size_t i = 0; i < kp.size(); ++i) {
                EXPECT_TRUE(kp.points[i].allFinite());
                EXPECT_TRUE(std::isfinite(kp.response[i]));
                const int64_t s = kp.source_index[i];
                ASSERT_LT(s, static_cast<int64_t>(cloud.size()));
                if (s < 0) continue;
                EXPECT_EQ(kp.points[i], cloud.points[static_cast<size_t>(s)]);
                if (i > 0) {
                    EXPECT_LT(kp.source_index[i - 1], s) << "sorted, unique";
                }
            }
        }
    }
}

TEST(Detectors, DoNotDependOnThreads) {
    const Cloud cube = cube_surface(8000, Vec3f(-0.3f, 0.2f, 1.f), 0.7f, 12);
    for (const auto& name : kDetectors) {
        SCOPED_TRACE(name);
        const Keypoints one = run(name, json::object(), cube, 1);
        EXPECT_TRUE(same(one, run(name, json::object(), cube, 2)));
        EXPECT_TRUE(same(one, run(name, json::object(), cube, 4)));
    }
    for (const char* method : {"harris3d", "harris3d_pcl"})
        for (const char* response : {"noble", "tomasi", "curvature"})
            EXPECT_TRUE(same(run(method, {{"response", response}}, cube, 1),
                             run(method, {{"response", response}}, cube, 3)));
}

// A detector that declares kSeedFree (MethodInfo::seed_free) has its detections shared by every
// fixed-count setting of a sweep (harness/pipeline.cpp), so it must give the same detections under
// any seed; `random` (seeded) is the control that this comparison sees a seed's use.
TEST(Detectors, SeedFreeOnesDoNotDependOnTheSeed) {
    const Cloud cube = cube_surface(6000, Vec3f(-0.2f, 0.1f, 1.f), 0.6f, 21);
    std::set<std::string> seed_free;
    for (const auto& [name, info] : Registry::get().methods())
        if (info.kind() == StageKind::detector && info.seed_free) seed_free.insert(name);
    const std::set<std::string> expected = {"harris3d",   "harris3d_pcl", "iss",
                                            "iss_open3d", "sift3d",       "uniform"};
    for (const auto& name : expected) EXPECT_TRUE(seed_free.count(name)) << name;
    for (const auto& name : seed_free) {
        SCOPED_TRACE(name);
        const Keypoints a = run(name, json::object(), cube, 1, 7);
        EXPECT_FALSE(a.points.empty()) << "a comparison of nothing";
        EXPECT_TRUE(same(a, run(name, json::object(), cube, 1, 0x9e3779b97f4a7c15ull)));
        EXPECT_TRUE(same(a, run(name, json::object(), cube, 2, 123)));
    }
    EXPECT_FALSE(Registry::get().method("random")->seed_free);
    EXPECT_FALSE(Registry::get().method("usip")->seed_free) << "seeded N-point subset";
    EXPECT_FALSE(
        same(run("random", json::object(), cube, 1, 7), run("random", json::object(), cube, 1, 8)));
}

TEST(Detectors, ErrorsNameTheMethod) {
    for (const auto& name : kDetectors) {
        try {
            run(name, json::object(), Cloud{});
            ADD_FAILURE() << name << " accepted an empty cloud";
        } catch (const Error& e) {
            EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
        }
        Cloud all_nan;
        all_nan.points.assign(3, Vec3f::Constant(std::numeric_limits<float>::quiet_NaN()));
        EXPECT_THROW(run(name, json::object(), all_nan), Error) << name;
    }
    EXPECT_THROW(run("harris3d", {{"response", "moravec"}}, two_planes()), ManifestError);
    EXPECT_THROW(run("iss", {{"salient_radius_m", 0.0}}, two_planes()), ManifestError);
    EXPECT_THROW(run("uniform", {{"leaf_m", -1.0}}, two_planes()), ManifestError);
    EXPECT_THROW(run("iss", {{"non_max_radius_m", 0.0}}, two_planes()), ManifestError);
}

}  // namespace
}  // namespace pcb
