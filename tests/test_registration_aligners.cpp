// The registered aligners (ransac, ransac_open3d, ransac_pcl_prerejective, icp) through the
// registry on synthetic keypoints and features with a known pose; errors for missing stages.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "core/error.hpp"
#include "core/random.hpp"
#include "core/registry.hpp"

namespace pcb {
namespace {

Pose known_pose() {
    Pose T = Pose::Identity();
    T.rotate(Eigen::AngleAxisd(30.0 * M_PI / 180.0, Vec3d(1, 2, 3).normalized()));
    T.pretranslate(Vec3d(1.5, -1.0, 0.8));
    return T;
}
double rte_m(const Pose& est, const Pose& gt) {
    return (est.translation() - gt.translation()).norm();
}
double rre_deg(const Pose& est, const Pose& gt) {
    const double c = ((gt.linear().transpose() * est.linear()).trace() - 1.0) / 2.0;
    return std::acos(std::clamp(c, -1.0, 1.0)) * 180.0 / M_PI;
}

// 300 source keypoints in a 20 m box; target keypoints are T * source (noise 2 mm) in reversed
// order. Each true pair shares a random 33-dim descriptor (plus 1e-3 noise), so the 1-NN finds
// it; 60% of the source rows get a descriptor of their own instead (wrong matches).
struct Scene {
    Keypoints kp_src, kp_dst;
    Features f_src, f_dst;
    Cloud cloud_src, cloud_dst;
    View src() const { return {&cloud_src, &kp_src, &f_src}; }
    View dst() const { return {&cloud_dst, &kp_dst, &f_dst}; }
};
Scene make_scene() {
    std::mt19937_64 rng(5);
    const size_t n = 300;
    const int dim = 33;
    Scene s;
    s.f_src.dim = s.f_dst.dim = dim;
    std::vector<std::vector<float>> shared(n), own(n);
    for (size_t i = 0; i < n; ++i) {
        Vec3f p;
        for (int d = 0; d < 3; ++d) p[d] = static_cast<float>(20.0 * uniform01(rng) - 10.0);
        s.kp_src.points.push_back(p);
        for (int d = 0; d < dim; ++d) shared[i].push_back(static_cast<float>(uniform01(rng)));
        for (int d = 0; d < dim; ++d) own[i].push_back(static_cast<float>(uniform01(rng)));
    }
    auto jitter = [&](float v) { return v + static_cast<float>(1e-3 * normal01(rng)); };
    for (size_t i = 0; i < n; ++i)
        for (int d = 0; d < dim; ++d)
            s.f_src.data.push_back(jitter(i % 5 < 2 ? shared[i][d] : own[i][d]));
    for (size_t k = 0; k < n; ++k) {
        const size_t i = n - 1 - k;
        const Vec3d noise(0.002 * normal01(rng), 0.002 * normal01(rng), 0.002 * normal01(rng));
        s.kp_dst.points.push_back(
            (known_pose() * s.kp_src.points[i].cast<double>() + noise).cast<float>());
        for (int d = 0; d < dim; ++d) s.f_dst.data.push_back(jitter(shared[i][d]));
    }
    s.cloud_src.points = s.kp_src.points;
    s.cloud_dst.points = s.kp_dst.points;
    return s;
}

// 1-NN matches that are true pairs (target row n - 1 - i): the inliers every peer should report.
// The nearest target row of each source row by brute force in double, independent of the
// matcher the aligners use.
int64_t true_matches(const Scene& s) {
    const size_t n = s.kp_src.size(), dim = static_cast<size_t>(s.f_src.dim);
    int64_t hits = 0;
    for (size_t i = 0; i < n; ++i) {
        double best = std::numeric_limits<double>::infinity();
        size_t arg = 0;
        for (size_t j = 0; j < n; ++j) {
            double d = 0.0;
            for (size_t k = 0; k < dim; ++k) {
                const double e = double(s.f_src.row(i)[k]) - s.f_dst.row(j)[k];
                d += e * e;
            }
            if (d < best) best = d, arg = j;
        }
        hits += arg == n - 1 - i;
    }
    return hits;
}

std::unique_ptr<Aligner> make(const std::string& name, const json& given) {
    const MethodInfo* info = Registry::get().method(name);
    if (!info || info->kind() != StageKind::aligner)
        throw Error(name + " is not a registered aligner");
    return info->make_aligner(resolve_params(info->params, given, name));
}

TEST(AlignerRegistry, EveryRegistrationAdapterIsRegisteredWithValidDefaults) {
    for (const char* name : {"ransac", "ransac_open3d", "ransac_pcl_prerejective", "icp"}) {
        SCOPED_TRACE(name);
        const MethodInfo* info = Registry::get().method(name);
        ASSERT_NE(info, nullptr);
        EXPECT_EQ(info->kind(), StageKind::aligner);
        EXPECT_FALSE(info->doc.empty());
        for (const auto& p : info->params) EXPECT_FALSE(p.doc.empty()) << p.name;
        EXPECT_NO_THROW(make(name, json::object()));
    }
}

TEST(AlignerPeers, EveryRansacRecoversTheKnownPoseAndIsDeterministic) {
    const Scene s = make_scene();
    for (const char* name : {"ransac", "ransac_open3d", "ransac_pcl_prerejective"}) {
        SCOPED_TRACE(name);
        const auto aligner = make(name, {{"inlier_threshold_m", 0.05}});
        Context c1{17, 1}, c2{17, 4};
        const Alignment a = aligner->align(s.src(), s.dst(), Pose::Identity(), c1);
        const Alignment b = aligner->align(s.src(), s.dst(), Pose::Identity(), c2);
        ASSERT_TRUE(a.converged);
        EXPECT_LT(rte_m(a.T_target_source, known_pose()), 0.02);
        EXPECT_LT(rre_deg(a.T_target_source, known_pose()), 0.1);
        EXPECT_EQ(a.correspondences, 300);
        EXPECT_EQ(a.inliers, true_matches(s));  // ~ the 2 in 5 rows with a shared descriptor
        EXPECT_TRUE(a.T_target_source.matrix() == b.T_target_source.matrix());
        EXPECT_EQ(a.ransac_iterations, b.ransac_iterations);
        EXPECT_EQ(a.inliers, b.inliers);
    }
}

TEST(RansacAdapter, ReportsTrialsAndFiltersMatches) {
    const Scene s = make_scene();
    Context ctx{3, 1};
    const Alignment a = make("ransac", {{"inlier_threshold_m", 0.05}})
                            ->align(s.src(), s.dst(), Pose::Identity(), ctx);
    // w ~ 0.4: ceil(log(0.01) / log(1 - w^3)) ~ 70 trials, unless found later (< 1%).
    const double w = static_cast<double>(true_matches(s)) / 300.0;
    EXPECT_GE(true_matches(s), 120);
    EXPECT_EQ(a.inliers, true_matches(s));
    EXPECT_EQ(a.ransac_iterations,
              static_cast<int64_t>(std::ceil(std::log(0.01) / std::log(1.0 - w * w * w))));
    const Alignment m = make("ransac", {{"inlier_threshold_m", 0.05}, {"mutual", true}})
                            ->align(s.src(), s.dst(), Pose::Identity(), ctx);
    EXPECT_LT(m.correspondences, 300);  // wrong matches are rarely mutual
    EXPECT_GE(m.correspondences, 120);  // true pairs are
    EXPECT_GE(m.inliers, 120);
    EXPECT_LE(m.inliers, true_matches(s));
}

TEST(RansacAdapter, NoMatchesKeepsTheInitialPose) {
    Scene s = make_scene();
    s.kp_src.points.resize(2);
    s.f_src.data.resize(2 * 33);
    Pose initial = Pose::Identity();
    initial.translate(Vec3d(1, 2, 3));
    Context ctx{3, 1};
    const Alignment a = make("ransac", json::object())->align(s.src(), s.dst(), initial, ctx);
    EXPECT_FALSE(a.converged);
    EXPECT_TRUE(a.T_target_source.isApprox(initial));
    EXPECT_EQ(a.correspondences, 2);
}

TEST(AlignerErrors, RansacFamiliesNeedDescriptorsAndIcpNeedsClouds) {
    const Scene s = make_scene();
    Context ctx{1, 1};
    for (const char* name : {"ransac", "ransac_open3d", "ransac_pcl_prerejective"}) {
        const View bare{&s.cloud_src, &s.kp_src, nullptr};
        try {
            make(name, json::object())->align(bare, s.dst(), Pose::Identity(), ctx);
            ADD_FAILURE() << name << " ran without features";
        } catch (const Error& e) {
            EXPECT_NE(std::string(e.what()).find(std::string(name) + ": needs a descriptor stage"),
                      std::string::npos)
                << e.what();
        }
    }
    EXPECT_THROW(make("icp", json::object())->align(View{}, s.dst(), Pose::Identity(), ctx), Error);
}

// Three unequal orthogonal walls and a bump: a cloud that pins all 6 degrees of freedom.
Cloud structured_cloud() {
    std::mt19937_64 rng(9);
    Cloud c;
    for (int i = 0; i < 3000; ++i) {
        const float a = static_cast<float>(uniform01(rng)), b = static_cast<float>(uniform01(rng));
        switch (i % 3) {
            case 0:
                c.points.emplace_back(2.0f * a, 1.0f * b, 0.3f * std::sin(3.0f * a));
                break;
            case 1:
                c.points.emplace_back(2.0f * a, 0.f, 1.5f * b);
                break;
            default:
                c.points.emplace_back(0.f, 1.0f * a, 1.5f * b);
                break;
        }
    }
    return c;
}

TEST(IcpRefine, ConvergesFromAPerturbedInitialPose) {
    const Cloud src = structured_cloud();
    Pose T_small = Pose::Identity();
    T_small.rotate(Eigen::AngleAxisd(10.0 * M_PI / 180.0, Vec3d(0, 0, 1)));
    T_small.pretranslate(Vec3d(0.3, -0.2, 0.1));
    Cloud dst;
    for (const auto& p : src.points)
        dst.points.push_back((T_small * p.cast<double>()).cast<float>());
    Pose initial = T_small;
    initial.rotate(Eigen::AngleAxisd(2.0 * M_PI / 180.0, Vec3d(1, 0, 0)));
    initial.pretranslate(Vec3d(0.04, 0.03, -0.02));
    for (const char* method : {"point_to_point", "point_to_plane"}) {
        SCOPED_TRACE(method);
        Context ctx{1, 2};
        const auto icp = make(
            "icp",
            {{"max_correspondence_distance_m", 0.3}, {"max_iterations", 100}, {"method", method}});
        const Alignment a =
            icp->align({&src, nullptr, nullptr}, {&dst, nullptr, nullptr}, initial, ctx);
        EXPECT_TRUE(a.converged);
        EXPECT_LT(rte_m(a.T_target_source, T_small), 2e-3);
        EXPECT_LT(rre_deg(a.T_target_source, T_small), 0.1);
        EXPECT_GT(a.inliers, 2990);
        EXPECT_EQ(a.ransac_iterations, 0);
    }
}

}  // namespace
}  // namespace pcb
