// Descriptor adapters (methods/descriptors): invariance under a rigid motion (a rotated and
// translated copy matches its original in feature space), one row per keypoint with NaN for
// undefined ones, dims, errors, thread independence, and fpfh_open3d = fpfh + own SPFH.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <random>
#include <string>

#include "core/error.hpp"
#include "core/registry.hpp"
#include "datasets/catalogue.hpp"
#include "datasets/sampling.hpp"

namespace pcb {
namespace {

// Parameters scaled for a unit-sphere mesh sampled with 6000 points (spacing ~0.02).
json test_params(const std::string& name) {
    json p = {{"radius_m", 0.15}};
    if (name != "usc") p["normal_radius_m"] = 0.05;
    if (name == "usc") p.update({{"minimal_radius_m", 0.015}, {"point_density_radius_m", 0.03}});
    return p;
}

Features describe(const std::string& name, const Cloud& cloud, const Keypoints& kp, int threads = 1,
                  json params = nullptr) {
    const MethodInfo* info = Registry::get().method(name);
    if (!info) throw Error("no method " + name);
    if (params.is_null()) params = test_params(name);
    Context ctx;
    ctx.threads = threads;
    return info->make_descriptor(resolve_params(info->params, params, name))
        ->describe(cloud, kp, ctx);
}

/// fandisk (a CAD part: planes, creases, corners) in the unit sphere, with mesh normals, coloured
/// by position so that colours move with the points.
Cloud structured_cloud(bool with_normals) {
    const Mesh mesh = normalize_unit_sphere(*catalogue_mesh("fandisk"));
    std::mt19937_64 rng(7);
    Cloud c = sample_surface_uniform(mesh, 6000, rng, with_normals);
    for (const auto& p : c.points) {
        const Vec3f q = (p + Vec3f::Ones()) * 127.0f;
        c.colors.push_back(Rgb8{static_cast<uint8_t>(q.x()), static_cast<uint8_t>(q.y()),
                                static_cast<uint8_t>(q.z())});
    }
    return c;
}

Cloud moved(const Cloud& c, const Pose& T) {
    Cloud out = c;
    const Eigen::Matrix3f R = T.linear().cast<float>();
    const Vec3f t = T.translation().cast<float>();
    for (auto& p : out.points) p = R * p + t;
    for (auto& n : out.normals) n = R * n;
    return out;
}

Keypoints every_nth(const Cloud& c, size_t n) {
    Keypoints kp;
    for (size_t i = 0; i < c.size(); i += n) {
        kp.points.push_back(c.points[i]);
        kp.source_index.push_back(static_cast<int64_t>(i));
        kp.response.push_back(1.0f);
    }
    return kp;
}

bool row_finite(const Features& f, size_t i) {
    for (int d = 0; d < f.dim; ++d)
        if (!std::isfinite(f.row(i)[d])) return false;
    return true;
}

bool row_nan(const Features& f, size_t i) {
    for (int d = 0; d < f.dim; ++d)
        if (!std::isnan(f.row(i)[d])) return false;
    return true;
}

/// Fraction of the keypoints defined in both whose nearest neighbour (L2) among b's defined rows
/// is the same keypoint.
double match_rate(const Features& a, const Features& b, size_t* defined = nullptr) {
    size_t same = 0, n = 0;
    for (size_t i = 0; i < a.size(); ++i) {
        if (!row_finite(a, i) || !row_finite(b, i)) continue;
        ++n;
        double best = std::numeric_limits<double>::infinity();
        size_t arg = 0;
        for (size_t j = 0; j < b.size(); ++j) {
            if (!row_finite(b, j)) continue;
            double sq = 0;
            for (int d = 0; d < a.dim; ++d) sq += std::pow(a.row(i)[d] - b.row(j)[d], 2);
            if (sq < best) best = sq, arg = j;
        }
        same += arg == i;
    }
    if (defined) *defined = n;
    return n ? double(same) / double(n) : 0.0;
}

Pose test_motion(bool translate) {
    Pose T = Pose::Identity();
    T.linear() = Eigen::AngleAxisd(0.9, Vec3d(1, 2, 3).normalized()).toRotationMatrix();
    if (translate) T.translation() = Vec3d(0.4, -1.3, 2.1);
    return T;
}

struct MatchCase {
    const char* name;
    double min_rate;  // measured rate minus a margin (see the report in each case)
};

class DescriptorRotated : public ::testing::TestWithParam<MatchCase> {};

// Mesh normals rotate with the cloud: the copy is moved by a rotation and a translation.
TEST_P(DescriptorRotated, NearestNeighbourIsTheSameKeypoint) {
    const Cloud a = structured_cloud(true);
    const Cloud b = moved(a, test_motion(true));
    const Keypoints kp_a = every_nth(a, 50), kp_b = every_nth(b, 50);
    const Features fa = describe(GetParam().name, a, kp_a), fb = describe(GetParam().name, b, kp_b);
    size_t defined = 0;
    const double rate = match_rate(fa, fb, &defined);
    std::printf("[ rate ] %s: %.3f of %zu keypoints\n", GetParam().name, rate, defined);
    EXPECT_GE(defined, kp_a.size() * 9 / 10);
    EXPECT_GE(rate, GetParam().min_rate);
}

// Measured (fandisk, 6000 points, 120 keypoints; PCL 1.13, Open3D 0.16): fpfh and fpfh_pcl 1.000,
// fpfh_open3d 0.983, shot 0.925, shot_color 0.933, usc 0.958, spin_image 1.000. SHOT and USC
// lose a few keypoints whose local frame is ambiguous (near-equal eigenvalues on planes), where
// float rounding of the moved copy flips an axis.
INSTANTIATE_TEST_SUITE_P(Descriptor, DescriptorRotated,
                         ::testing::Values(MatchCase{"fpfh", 0.9}, MatchCase{"fpfh_pcl", 0.9},
                                           MatchCase{"fpfh_open3d", 0.9}, MatchCase{"shot", 0.8},
                                           MatchCase{"shot_color", 0.8}, MatchCase{"shot_pcl", 0.8},
                                           MatchCase{"shot_color_pcl", 0.8}, MatchCase{"usc", 0.85},
                                           MatchCase{"spin_image", 0.9}),
                         [](const auto& info) { return std::string(info.param.name); });

// Estimated normals (the cloud has none) are oriented towards the origin, so the copy is only
// rotated about the origin: its normals are the rotated normals of the original.
TEST(DescriptorEstimatedNormals, RotatedCopyMatches) {
    Cloud a = structured_cloud(false);
    const Cloud b = moved(a, test_motion(false));
    const Keypoints kp_a = every_nth(a, 50), kp_b = every_nth(b, 50);
    for (const char* name : {"fpfh", "shot", "spin_image"}) {
        const double rate = match_rate(describe(name, a, kp_a), describe(name, b, kp_b));
        std::printf("[ rate ] %s (estimated normals): %.3f\n", name, rate);
        EXPECT_GE(rate, name == std::string("shot") ? 0.8 : 0.9) << name;  // 1.0, 0.917, 1.0
    }
}

const char* const kAll[] = {"fpfh",       "fpfh_pcl",       "fpfh_open3d", "shot",      "shot_pcl",
                            "shot_color", "shot_color_pcl", "usc",         "spin_image"};

TEST(DescriptorDims, OneRowPerKeypointOfTheDocumentedDim) {
    const Cloud c = structured_cloud(true);
    const Keypoints kp = every_nth(c, 500);
    const std::map<std::string, int> dims = {
        {"fpfh", 33},        {"fpfh_pcl", 33},     {"fpfh_open3d", 33},
        {"shot", 352},       {"shot_color", 1344}, {"usc", 1960},
        {"spin_image", 153}, {"shot_pcl", 352},    {"shot_color_pcl", 1344}};
    for (const char* name : kAll) {
        const Features f = describe(name, c, kp);
        EXPECT_EQ(f.descriptor, name);
        EXPECT_EQ(f.dim, dims.at(name)) << name;
        EXPECT_EQ(f.size(), kp.size()) << name;
        EXPECT_EQ(f.data.size(), kp.size() * static_cast<size_t>(f.dim)) << name;
    }
    json p = test_params("spin_image");
    p["image_width"] = 4;
    EXPECT_EQ(describe("spin_image", c, kp, 1, p).dim, 5 * 9);
}

TEST(DescriptorNan, IsolatedKeypointGetsANanRowOthersStayDefined) {
    Cloud c = structured_cloud(true);
    Keypoints kp = every_nth(c, 1000);
    c.push_from(c, 0);
    c.points.back() = Vec3f(50, 50, 50);  // far from everything
    kp.points.push_back(c.points.back());
    kp.source_index.push_back(static_cast<int64_t>(c.size() - 1));
    kp.response.push_back(1.0f);
    for (const char* name : kAll) {
        const Features f = describe(name, c, kp);
        ASSERT_EQ(f.size(), kp.size()) << name;
        EXPECT_TRUE(row_nan(f, kp.size() - 1)) << name;
        for (size_t i = 0; i + 1 < kp.size(); ++i) EXPECT_TRUE(row_finite(f, i)) << name << i;
    }
}

TEST(DescriptorNan, KeypointWithoutNormalGetsANanRow) {
    Cloud c = structured_cloud(true);
    c.normals[0] = Vec3f::Constant(std::numeric_limits<float>::quiet_NaN());
    const Keypoints kp = every_nth(c, 1000);  // keypoint 0 is point 0
    for (const char* name : {"fpfh", "fpfh_open3d", "shot", "shot_color", "shot_pcl",
                             "shot_color_pcl", "spin_image"}) {
        const Features f = describe(name, c, kp);
        EXPECT_TRUE(row_nan(f, 0)) << name;
        EXPECT_TRUE(row_finite(f, 1)) << name;
    }
    EXPECT_TRUE(row_finite(describe("usc", c, kp), 0));  // usc uses no normals
}

TEST(DescriptorOffSurface, KeypointWithoutSourceIndexIsDescribed) {
    const Cloud c = structured_cloud(true);
    Keypoints kp = every_nth(c, 1000);
    kp.points[1] += Vec3f(0.003f, -0.002f, 0.001f);
    kp.source_index[1] = -1;
    for (const char* name : kAll) EXPECT_TRUE(row_finite(describe(name, c, kp), 1)) << name;
}

TEST(ShotColor, CloudWithoutColoursIsAClearError) {
    Cloud c = structured_cloud(true);
    c.colors.clear();
    for (const std::string name : {"shot_color", "shot_color_pcl"}) {
        try {
            describe(name, c, every_nth(c, 100));
            FAIL() << "no error";
        } catch (const Error& e) {
            EXPECT_NE(std::string(e.what()).find(name + ": the cloud has no colours"),
                      std::string::npos)
                << e.what();
        }
    }
}

TEST(DescriptorEdges, EmptyKeypointsAndEmptyCloud) {
    const Cloud c = structured_cloud(true);
    for (const char* name : kAll) {
        const Features f = describe(name, c, Keypoints{});
        EXPECT_EQ(f.size(), 0u) << name;
        EXPECT_TRUE(f.data.empty()) << name;
        EXPECT_GT(f.dim, 0) << name;
        try {
            describe(name, Cloud{}, Keypoints{});
            ADD_FAILURE() << name << ": no error for an empty cloud";
        } catch (const Error& e) {
            EXPECT_EQ(std::string(e.what()).rfind(std::string(name) + ":", 0), 0u) << e.what();
        }
    }
}

TEST(DescriptorThreads, OneAndTwoThreadsGiveIdenticalRows) {
    Cloud c = structured_cloud(false);  // normals estimated with the thread count too
    const Keypoints kp = every_nth(c, 40);
    for (const char* name : kAll) {
        const Features one = describe(name, c, kp, 1), two = describe(name, c, kp, 2);
        ASSERT_EQ(one.data.size(), two.data.size()) << name;
        size_t differ = 0;
        for (size_t i = 0; i < one.data.size(); ++i)
            differ += !(one.data[i] == two.data[i] ||
                        (std::isnan(one.data[i]) && std::isnan(two.data[i])));
        EXPECT_EQ(differ, 0u) << name;
    }
}

// Open3D adds the point's own SPFH to PCL's FPFH (fpfh_open3d.cpp): with max_nn not binding,
// fpfh_open3d - fpfh is an SPFH: non-negative, each 11-bin part summing to 100.
TEST(FpfhOpen3d, EqualsPclFpfhPlusOwnSpfh) {
    const Cloud c = structured_cloud(true);
    const Keypoints kp = every_nth(c, 100);
    json p = test_params("fpfh_open3d");
    p["max_nn"] = 1000;  // more than the ~100 points within radius_m
    const Features o3d = describe("fpfh_open3d", c, kp, 1, p), pcl = describe("fpfh_pcl", c, kp);
    double worst_neg = 0, worst_sum = 0;
    for (size_t i = 0; i < kp.size(); ++i) {
        ASSERT_TRUE(row_finite(o3d, i) && row_finite(pcl, i)) << i;
        for (int part = 0; part < 3; ++part) {
            double sum = 0;
            for (int d = part * 11; d < part * 11 + 11; ++d) {
                const double diff = double(o3d.row(i)[d]) - pcl.row(i)[d];
                worst_neg = std::min(worst_neg, diff);
                sum += diff;
            }
            worst_sum = std::max(worst_sum, std::abs(sum - 100.0));
        }
    }
    std::printf("[ o3d-pcl ] most negative bin difference %.2e, worst |part sum - 100| %.2e\n",
                worst_neg, worst_sum);
    EXPECT_GT(worst_neg, -1e-3);
    EXPECT_LT(worst_sum, 1e-2);
}

}  // namespace
}  // namespace pcb
