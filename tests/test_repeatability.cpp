// Keypoint repeatability (docs/metrics.md "Keypoint repeatability") on hand-built sets and against
// a brute-force twin, and the fixed-count protocol helper (metrics/keypoint_select.hpp).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>

#include "core/error.hpp"
#include "core/random.hpp"
#include "core/registry.hpp"
#include "metrics/keypoint_select.hpp"

namespace pcb {
namespace {

std::map<std::string, double> eval(const std::string& metric, const MetricInput& in,
                                   const json& params = json::object()) {
    const MetricInfo* m = Registry::get().metric(metric);
    if (!m) throw Error("metric not registered: " + metric);
    return m->compute(in, resolve_params(m->params, params, "test"));
}

Keypoints keypoints(std::vector<Vec3f> pts) {
    Keypoints k;
    k.points = std::move(pts);
    k.source_index.assign(k.points.size(), -1);
    k.response.assign(k.points.size(), 1.f);
    return k;
}

MetricInput pair(const Keypoints& a, const Keypoints& b, const Pose& T_ab,
                 const Cloud* cloud_b = nullptr) {
    MetricInput in;
    in.kp_a = &a, in.kp_b = &b, in.T_ab = &T_ab, in.cloud_b = cloud_b;
    return in;
}

Pose test_pose() {
    Pose T = Pose::Identity();
    T.linear() = Eigen::AngleAxisd(0.7, Vec3d(1, 2, 3).normalized()).matrix();
    T.translation() = Vec3d(5, -2, 1);
    return T;
}

// Points of A mapped into B's frame (inverse of T_AB), so that T_AB maps them back.
std::vector<Vec3f> to_b(const std::vector<Vec3f>& pts_a, const Pose& T_ab) {
    std::vector<Vec3f> out;
    for (const auto& p : pts_a) out.push_back((T_ab.inverse() * p.cast<double>()).cast<float>());
    return out;
}

const std::vector<Vec3f> kSquare = {Vec3f(-2, 0, 0), Vec3f(-2, 2, 0), Vec3f(2, 0, 0),
                                    Vec3f(2, 2, 0)};

TEST(Repeatability, OneKeypointMovedBeyondEps) {
    const Pose T_ab = test_pose();
    const Keypoints a = keypoints(kSquare);
    std::vector<Vec3f> moved = kSquare;
    moved[1] += Vec3f(0, 0, 0.8f);  // beyond eps = 0.5
    moved[2] += Vec3f(0.3f, 0, 0);  // within eps
    Keypoints b = keypoints(to_b(moved, T_ab));
    b.points.push_back(Vec3f(100, 100, 100));  // extra keypoints of B do not count
    EXPECT_DOUBLE_EQ(eval("repeatability", pair(a, b, T_ab)).at("repeatability"), 0.75);
    EXPECT_DOUBLE_EQ(eval("repeatability", pair(a, b, T_ab), {{"eps", 0.9}}).at("repeatability"),
                     1.0);
    EXPECT_DOUBLE_EQ(eval("repeatability", pair(a, b, T_ab), {{"eps", 0.2}}).at("repeatability"),
                     0.5);
    const Keypoints none;
    EXPECT_EQ(eval("repeatability", pair(a, none, T_ab)).at("repeatability"), 0.0);
}

TEST(Repeatability, EpsBoundaryIsStrict) {
    Pose T_ab = Pose::Identity();
    T_ab.translation() = Vec3d(1, 0, 0);  // exact in binary: the mapped distance is exactly 0.5
    const Keypoints a = keypoints({Vec3f(0, 0, 0)});
    const Keypoints at = keypoints({Vec3f(-0.5f, 0, 0)});  // maps to (0.5, 0, 0)
    EXPECT_EQ(eval("repeatability", pair(a, at, T_ab)).at("repeatability"), 0.0);
    const Keypoints inside = keypoints({Vec3f(-0.5f - 1e-6f, 0, 0)});  // maps to 0.499999
    EXPECT_EQ(eval("repeatability", pair(a, inside, T_ab)).at("repeatability"), 1.0);
}

TEST(Repeatability, MatchesBruteForce) {
    std::mt19937_64 rng(5);
    auto random_set = [&rng](size_t n) {
        std::vector<Vec3f> p;
        for (size_t i = 0; i < n; ++i)
            p.emplace_back(10 * uniform01(rng), 10 * uniform01(rng), 3 * uniform01(rng));
        return keypoints(p);
    };
    const Pose T_ab = test_pose();
    for (double eps : {0.3, 0.5, 1.0}) {
        const Keypoints a = random_set(300), b_in_a = random_set(250);
        const Keypoints b = keypoints(to_b(b_in_a.points, T_ab));
        double hits = 0;
        for (const auto& p : a.points) {
            double best = 1e300;
            for (const auto& q : b.points)
                best = std::min(best, (p.cast<double>() - T_ab * q.cast<double>()).norm());
            hits += best < eps;
        }
        EXPECT_DOUBLE_EQ(
            eval("repeatability", pair(a, b, T_ab), {{"eps", eps}}).at("repeatability"),
            hits / 300);
    }
}

TEST(Repeatability, MissingInputsAreErrors) {
    const Pose T = Pose::Identity();
    const Keypoints a = keypoints(kSquare), empty;
    EXPECT_THROW(eval("repeatability", pair(empty, a, T)), Error);
    MetricInput in = pair(a, a, T);
    in.kp_a = nullptr;
    EXPECT_THROW(eval("repeatability", in), Error);
    in = pair(a, a, T), in.kp_b = nullptr;
    EXPECT_THROW(eval("repeatability", in), Error);
    in = pair(a, a, T), in.T_ab = nullptr;
    EXPECT_THROW(eval("repeatability", in), Error);
    EXPECT_THROW(eval("repeatability_visible", pair(a, a, T)), Error);  // no cloud_b
    const Cloud no_points;
    EXPECT_THROW(eval("repeatability_visible", pair(a, a, T, &no_points)), Error);
    EXPECT_THROW(eval("repeatability", pair(a, a, T), {{"eps", 0.0}}), ManifestError);
}

// Cloud B covers only the x > 0 half of A's keypoints (a patch around each, in B's frame).
Cloud half_cloud_b(const Pose& T_ab) {
    std::vector<Vec3f> pts;
    for (const auto& k : kSquare) {
        if (k.x() < 0) continue;
        for (int i = -2; i <= 2; ++i)
            for (int j = -2; j <= 2; ++j) pts.push_back(k + Vec3f(0.1f * i, 0.1f * j, 0.f));
    }
    Cloud c;
    c.points = to_b(pts, T_ab);
    return c;
}

TEST(Repeatability, VisibleCountsOnlyKeypointsSeenInB) {
    const Pose T_ab = test_pose();
    const Keypoints a = keypoints(kSquare);
    std::vector<Vec3f> moved = kSquare;
    moved[3] += Vec3f(0, 0, 1.f);  // a visible keypoint, not repeated
    const Keypoints b = keypoints(to_b(moved, T_ab));
    const Cloud cloud_b = half_cloud_b(T_ab);
    const auto v = eval("repeatability_visible", pair(a, b, T_ab, &cloud_b));
    EXPECT_EQ(v.at("visible_keypoints"), 2.0);
    EXPECT_EQ(v.at("repeatability_abs"), 1.0);
    EXPECT_DOUBLE_EQ(v.at("repeatability_visible"), 0.5);
    EXPECT_DOUBLE_EQ(eval("repeatability", pair(a, b, T_ab)).at("repeatability"), 0.75);
    // A radius wide enough to reach the far half makes every keypoint visible.
    const auto wide =
        eval("repeatability_visible", pair(a, b, T_ab, &cloud_b), {{"visible_radius", 5.0}});
    EXPECT_EQ(wide.at("visible_keypoints"), 4.0);
    EXPECT_EQ(wide.at("repeatability_abs"), 3.0);
    EXPECT_DOUBLE_EQ(wide.at("repeatability_visible"), 0.75);
}

TEST(Repeatability, NoVisibleKeypointLeavesTheShareAbsent) {
    const Pose T_ab = test_pose();
    const Keypoints a = keypoints({kSquare[0], kSquare[1]});  // both in the unseen half
    const Cloud cloud_b = half_cloud_b(T_ab);
    const auto v = eval("repeatability_visible", pair(a, a, T_ab, &cloud_b));
    EXPECT_EQ(v.at("visible_keypoints"), 0.0);
    EXPECT_EQ(v.at("repeatability_abs"), 0.0);
    EXPECT_EQ(v.count("repeatability_visible"), 0u);
}

// ---- fixed-count protocol ----

Cloud grid_cloud(size_t n) {
    Cloud c;
    for (size_t i = 0; i < n; ++i) c.points.emplace_back(static_cast<float>(i), 0.f, 1.f);
    return c;
}

Keypoints detections(const Cloud& cloud, std::vector<int64_t> idx, std::vector<float> resp) {
    Keypoints k;
    for (int64_t i : idx) k.points.push_back(cloud.points[static_cast<size_t>(i)]);
    k.source_index = std::move(idx);
    k.response = std::move(resp);
    return k;
}

TEST(KeypointSelect, StrongestResponsesTiesByLowerIndex) {
    const Cloud cloud = grid_cloud(50);
    const Keypoints det =
        detections(cloud, {10, 11, 12, 13, 14, 15, 16}, {0.5f, 0.9f, 0.5f, 0.1f, 0.9f, NAN, 0.3f});
    const FixedCount f = select_fixed_count(det, cloud, 3, 1);
    EXPECT_EQ(f.padded, 0u);
    EXPECT_EQ(f.keypoints.source_index, (std::vector<int64_t>{11, 14, 10}));
    EXPECT_EQ(f.keypoints.response, (std::vector<float>{0.9f, 0.9f, 0.5f}));
    EXPECT_EQ(f.keypoints.points[2], cloud.points[10]);
    // NaN ranks last.
    EXPECT_EQ(select_fixed_count(det, cloud, 7, 1).keypoints.source_index.back(), 15);
}

TEST(KeypointSelect, PadsWithDistinctUnusedCloudPoints) {
    const Cloud cloud = grid_cloud(100);
    const Keypoints det = detections(cloud, {3, 7, 9}, {1.f, 2.f, 3.f});
    const FixedCount f = select_fixed_count(det, cloud, 30, 42);
    ASSERT_EQ(f.keypoints.size(), 30u);
    ASSERT_EQ(f.keypoints.source_index.size(), 30u);
    ASSERT_EQ(f.keypoints.response.size(), 30u);
    EXPECT_EQ(f.padded, 27u);
    EXPECT_EQ((std::vector<int64_t>(f.keypoints.source_index.begin(),
                                    f.keypoints.source_index.begin() + 3)),
              (std::vector<int64_t>{9, 7, 3}));
    std::set<int64_t> seen(f.keypoints.source_index.begin(), f.keypoints.source_index.end());
    EXPECT_EQ(seen.size(), 30u);  // distinct, none repeats a detection
    for (size_t i = 3; i < 30; ++i) {
        const int64_t s = f.keypoints.source_index[i];
        ASSERT_GE(s, 0);
        ASSERT_LT(s, 100);
        EXPECT_EQ(f.keypoints.points[i], cloud.points[static_cast<size_t>(s)]);
        EXPECT_EQ(f.keypoints.response[i], 0.f);
    }
    // Same seed, same picks; another seed, other padding.
    const FixedCount again = select_fixed_count(det, cloud, 30, 42);
    EXPECT_EQ(again.keypoints.source_index, f.keypoints.source_index);
    EXPECT_EQ(again.keypoints.points, f.keypoints.points);
    EXPECT_NE(select_fixed_count(det, cloud, 30, 43).keypoints.source_index,
              f.keypoints.source_index);
}

TEST(KeypointSelect, PaddingCanUseTheWholeCloud) {
    const Cloud cloud = grid_cloud(8);
    const Keypoints det = detections(cloud, {0, 5, 2}, {1.f, 1.f, 1.f});
    const FixedCount f = select_fixed_count(det, cloud, 8, 9);
    EXPECT_EQ(f.padded, 5u);
    std::set<int64_t> seen(f.keypoints.source_index.begin(), f.keypoints.source_index.end());
    EXPECT_EQ(seen, (std::set<int64_t>{0, 1, 2, 3, 4, 5, 6, 7}));
    // Detections that are not cloud points (source_index -1) block nothing.
    Keypoints off;
    off.points = {Vec3f(0.5f, 0.5f, 0.5f)};
    off.response = {1.f};
    const FixedCount g = select_fixed_count(off, cloud, 8, 9);
    EXPECT_EQ(g.padded, 7u);
    EXPECT_EQ(g.keypoints.source_index[0], -1);
}

// Padding never takes a non-finite point (a NaN keypoint would be dropped by every descriptor
// and count as non-repeatable), and the size check counts finite points only.
TEST(KeypointSelect, PaddingSkipsNonFinitePoints) {
    Cloud cloud = grid_cloud(10);
    for (size_t i : {1u, 4u, 8u}) cloud.points[i].x() = NAN;
    const Keypoints det = detections(cloud, {0}, {1.f});
    const FixedCount f = select_fixed_count(det, cloud, 7, 3);
    std::set<int64_t> seen(f.keypoints.source_index.begin(), f.keypoints.source_index.end());
    EXPECT_EQ(seen, (std::set<int64_t>{0, 2, 3, 5, 6, 7, 9}));
    EXPECT_THROW(select_fixed_count(det, cloud, 8, 3), Error);
}

TEST(KeypointSelect, RandomOrderDrawsAmongDetections) {
    const Cloud cloud = grid_cloud(40);
    std::vector<int64_t> idx;
    std::vector<float> resp;
    for (int64_t i = 0; i < 20; ++i) idx.push_back(i + 10), resp.push_back(static_cast<float>(i));
    const Keypoints det = detections(cloud, idx, resp);
    const auto top = select_fixed_count(det, cloud, 5, 1).keypoints.source_index;
    EXPECT_EQ(top, (std::vector<int64_t>{29, 28, 27, 26, 25}));
    std::set<std::vector<int64_t>> draws;
    for (uint64_t seed = 0; seed < 10; ++seed) {
        const FixedCount f = select_fixed_count(det, cloud, 5, seed, true);
        EXPECT_EQ(f.padded, 0u);
        const auto& s = f.keypoints.source_index;
        EXPECT_EQ(std::set<int64_t>(s.begin(), s.end()).size(), 5u);
        for (int64_t i : s) EXPECT_TRUE(i >= 10 && i < 30) << i;
        EXPECT_EQ(select_fixed_count(det, cloud, 5, seed, true).keypoints.source_index, s);
        draws.insert(s);
    }
    EXPECT_GT(draws.size(), 5u);  // not the top-k every time
    // Fewer detections than k: all of them, then padding.
    const FixedCount all = select_fixed_count(det, cloud, 25, 3, true);
    EXPECT_EQ(all.padded, 5u);
    // Responses are not needed for a random draw.
    Keypoints bare = det;
    bare.response.clear();
    EXPECT_NO_THROW(select_fixed_count(bare, cloud, 5, 3, true));
    EXPECT_THROW(select_fixed_count(bare, cloud, 5, 3), Error);
}

TEST(KeypointSelect, TooSmallCloudIsAnError) {
    const Cloud cloud = grid_cloud(5);
    const Keypoints det = detections(cloud, {0, 1}, {1.f, 2.f});
    EXPECT_THROW(select_fixed_count(det, cloud, 8, 1), Error);
    EXPECT_THROW(select_fixed_count(det, cloud, 8, 1, true), Error);
    EXPECT_EQ(select_fixed_count(det, cloud, 5, 1).padded, 3u);
}

}  // namespace
}  // namespace pcb
