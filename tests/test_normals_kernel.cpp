// Our normals kernel (kernels/normals, method `normals`) against two independent references: PCL
// itself (`normals_pcl`, NormalEstimationOMP, through the registry) on a crop of a raw 640x480
// room_scan view and of a lidar_street scan, and a brute-force naive twin (every point tested,
// covariance in double, Eigen's SelfAdjointEigenSolver) on small clouds: a plane, a sphere,
// collinear points, fewer than 3 neighbours, duplicates, the strict radius test. Also: 1/2/3
// threads bit for bit, and the stage's drop / keep of undefined normals.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <random>

#include "core/registry.hpp"
#include "kernels/normals/normals_kernel.hpp"
#include "tests/kernel_crops.hpp"

namespace pcb {
namespace {

Cloud run(const std::string& name, const json& params, const Cloud& in, int threads = 1,
          double* dropped = nullptr) {
    const MethodInfo* info = Registry::get().method(name);
    EXPECT_NE(info, nullptr) << name;
    Context ctx{7, threads};
    Cloud out = info->make_cloud_stage(resolve_params(info->params, params, name))->apply(in, ctx);
    if (dropped) *dropped = ctx.counts["dropped"];
    return out;
}

double angle(const Vec3d& a, const Vec3d& b) { return std::atan2(a.cross(b).norm(), a.dot(b)); }
Vec3d d(const Vec3f& v) { return v.cast<double>(); }

// The naive twin of one point: neighbours by testing every point with the definition's float
// test, mean and covariance in double, Eigen's solver, flipped towards the viewpoint in double.
struct Twin {
    size_t neighbours = 0;
    bool zero = false;  // the covariance is exactly 0 (all neighbours coincide)
    Vec3d normal = Vec3d::Zero();
    double l[3] = {0, 0, 0};  // eigenvalues, ascending
    double curvature = 0;
    double gap() const { return (l[1] - l[0]) / std::max(1e-300, l[0] + l[1] + l[2]); }
};

Twin twin(const std::vector<Vec3f>& pts, size_t i, double r, const Vec3f& vp) {
    const float r2 = static_cast<float>(r * r);
    std::vector<Vec3d> nb;
    for (const Vec3f& p : pts) {
        const float dx = p.x() - pts[i].x(), dy = p.y() - pts[i].y(), dz = p.z() - pts[i].z();
        if (dx * dx + dy * dy + dz * dz < r2) nb.push_back(d(p));
    }
    Twin t;
    t.neighbours = nb.size();
    if (nb.size() < 3) return t;
    Vec3d mean = Vec3d::Zero();
    for (const auto& p : nb) mean += p;
    mean /= double(nb.size());
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (const auto& p : nb) cov += (p - mean) * (p - mean).transpose();
    cov /= double(nb.size());
    t.zero = cov.isZero(0.0);
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
    for (int k = 0; k < 3; ++k) t.l[k] = es.eigenvalues()(k);
    t.normal = es.eigenvectors().col(0);
    if ((d(vp) - d(pts[i])).dot(t.normal) < 0) t.normal = -t.normal;
    const double trace = t.l[0] + t.l[1] + t.l[2];
    t.curvature = trace != 0 ? std::fabs(t.l[0] / trace) : 0;
    return t;
}

using test::crop;
using test::room_view_crop;
Cloud lidar_crop() { return test::lidar_crop(4.0); }

// Ours and PCL's through the registry (undefined kept, so the points align): NaN alike, >= 99.9 %
// within 1e-5 rad, and every point beyond it explained by float rounding: both sum the same float
// terms in another order, so their covariances differ by about eps sqrt(n) E|p - q|^2 (the
// uncentred second moment about the point, PCL's K), which turns the normal by that over the gap
// l1 - l0 of the two smallest eigenvalues (by the double twin); the angle must stay below it.
void expect_pcl_agreement(const Cloud& c, double r, const char* what) {
    const json params = {{"radius_m", r}, {"undefined", "keep"}};
    const Cloud ours = run("normals", params, c, 2), pcl = run("normals_pcl", params, c, 2);
    ASSERT_EQ(ours.size(), c.size());
    ASSERT_EQ(pcl.size(), c.size());
    size_t defined = 0, within = 0;
    double worst = 0;
    std::vector<size_t> outliers;
    for (size_t i = 0; i < c.size(); ++i) {
        ASSERT_EQ(ours.points[i], pcl.points[i]);
        const bool a = ours.normals[i].allFinite(), b = pcl.normals[i].allFinite();
        EXPECT_EQ(a, b) << what << " point " << i;
        if (!a || !b) continue;
        ++defined;
        const double e = angle(d(ours.normals[i]), d(pcl.normals[i]));
        worst = std::max(worst, e);
        if (e <= 1e-5)
            ++within;
        else
            outliers.push_back(i);
    }
    const double frac = double(within) / double(std::max<size_t>(defined, 1));
    std::printf("%s: %zu points, %zu defined, %.5f %% within 1e-5 rad of PCL, largest %.3g rad\n",
                what, c.size(), defined, 100 * frac, worst);
    EXPECT_GT(defined, c.size() * 9 / 10) << what;
    EXPECT_GE(frac, 0.999) << what;
    for (const size_t i : outliers) {
        const Twin t = twin(c.points, i, r, Vec3f::Zero());
        double m2 = 0;  // E|p - q|^2 over the neighbours
        const float r2 = static_cast<float>(r * r);
        for (const Vec3f& p : c.points) {
            const float dx = p.x() - c.points[i].x(), dy = p.y() - c.points[i].y(),
                        dz = p.z() - c.points[i].z();
            if (dx * dx + dy * dy + dz * dz < r2) m2 += d(p - c.points[i]).squaredNorm();
        }
        m2 /= double(t.neighbours);
        const double bound = std::numeric_limits<float>::epsilon() *
                             std::sqrt(double(t.neighbours)) * m2 / (t.l[1] - t.l[0]);
        const double e = angle(d(ours.normals[i]), d(pcl.normals[i]));
        std::printf(
            "  outlier %zu: %.3g rad (ours %.3g, PCL %.3g from the double twin), %zu neighbours, "
            "gap (l1 - l0) / trace %.3g, rounding bound %.3g rad\n",
            i, e, angle(d(ours.normals[i]), t.normal), angle(d(pcl.normals[i]), t.normal),
            t.neighbours, t.gap(), bound);
        EXPECT_LT(e, bound) << what << " point " << i;
    }
}

TEST(NormalsKernel, AgreesWithPclOnARawRoomViewCrop) {
    expect_pcl_agreement(room_view_crop(0.3), 0.1, "room_scan 640x480 crop");
}

TEST(NormalsKernel, AgreesWithPclOnALidarScanCrop) {
    expect_pcl_agreement(lidar_crop(), 0.9, "lidar_street crop");
}

TEST(NormalsKernel, ResultDoesNotDependOnThreads) {
    const Cloud c = room_view_crop(0.2);
    ASSERT_GT(c.size(), 4000u);  // several chunks per thread
    const auto one = normals::estimate(c.points, 0.1, Vec3f::Zero(), 1);
    for (const int t : {2, 3}) {
        const auto other = normals::estimate(c.points, 0.1, Vec3f::Zero(), t);
        ASSERT_EQ(other.normals.size(), one.normals.size());
        EXPECT_EQ(std::memcmp(other.normals.data(), one.normals.data(),
                              one.normals.size() * sizeof(Vec3f)),
                  0)
            << t << " threads";
        EXPECT_EQ(std::memcmp(other.curvature.data(), one.curvature.data(),
                              one.curvature.size() * sizeof(float)),
                  0)
            << t << " threads";
    }
}

// Every point against the twin: defined alike; where the twin's two smallest eigenvalues are
// apart, the normal within `tol` rad and the curvature close. Returns the points compared.
size_t expect_twin_agreement(const std::vector<Vec3f>& pts, double r, const Vec3f& vp, double tol,
                             const char* what) {
    const auto ours = normals::estimate(pts, r, vp, 2);
    size_t compared = 0;
    double worst = 0;
    for (size_t i = 0; i < pts.size(); ++i) {
        const Twin t = twin(pts, i, r, vp);
        const bool defined = ours.normals[i].allFinite();
        if (t.neighbours < 3) {
            EXPECT_FALSE(defined) << what << " " << i;
            EXPECT_TRUE(std::isnan(ours.curvature[i])) << what << " " << i;
            continue;
        }
        if (t.zero) {  // PCL: 0 / 0 normal, curvature 0
            EXPECT_FALSE(defined) << what << " " << i;
            EXPECT_EQ(ours.curvature[i], 0.0f) << what << " " << i;
            continue;
        }
        if (t.gap() < 1e-3) continue;
        EXPECT_TRUE(defined) << what << " " << i;
        if (!defined) continue;
        ++compared;
        const double e = angle(d(ours.normals[i]), t.normal);
        worst = std::max(worst, e);
        EXPECT_LE(e, tol) << what << " " << i;
        EXPECT_NEAR(ours.curvature[i], t.curvature, 1e-5 + 1e-3 * t.curvature) << what << " " << i;
    }
    std::printf("%s: %zu of %zu points compared, largest angle to the twin %.3g rad\n", what,
                compared, pts.size(), worst);
    return compared;
}

TEST(NormalsKernel, AgreesWithTheTwinOnANoisyPlane) {
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f), noise(-1e-3f, 1e-3f);
    std::vector<Vec3f> pts;
    for (int i = 0; i < 2500; ++i) {
        const float x = u(rng), y = u(rng);
        pts.emplace_back(x, y, 0.3f * x - 0.2f * y + 1.0f + noise(rng));
    }
    EXPECT_GT(expect_twin_agreement(pts, 0.15, Vec3f::Zero(), 1e-4, "plane"), 2400u);
    // Towards the viewpoint (below the plane): n . (0, 0, -1) > 0.
    const auto ours = normals::estimate(pts, 0.15, Vec3f::Zero(), 1);
    for (const auto& n : ours.normals) EXPECT_LT(n.z(), -0.9f);
}

TEST(NormalsKernel, AgreesWithTheTwinOnASphere) {
    std::mt19937_64 rng(4);
    std::normal_distribution<float> g(0.0f, 1.0f);
    std::vector<Vec3f> pts;
    for (int i = 0; i < 3000; ++i) {
        Vec3f p(g(rng), g(rng), g(rng));
        pts.push_back(p.normalized() + Vec3f(0.5f, -0.25f, 3.0f));
    }
    EXPECT_GT(expect_twin_agreement(pts, 0.25, Vec3f::Zero(), 1e-4, "sphere"), 2900u);
    const auto out = normals::estimate(pts, 0.25, Vec3f(0.5f, -0.25f, 3.0f), 1);  // the centre
    for (size_t i = 0; i < pts.size(); ++i)  // inward, nearly radial (random sampling)
        EXPECT_LT(angle(d(out.normals[i]), d(Vec3f(0.5f, -0.25f, 3.0f) - pts[i])), 0.15);
}

// Collinear points have no plane: the twin sees a line (l1 ~ 0). PCL's eigen33 then returns the
// largest cross product of the rows of a rank-1 matrix, i.e. float rounding noise (not even
// perpendicular to the line), or 0 / 0 = NaN when the rows are exactly rank 1: a line along an
// axis gives NaN normals, ours as PCL's; a skew line unit-or-NaN normals, curvature ~ 0.
TEST(NormalsKernel, CollinearPoints) {
    std::vector<Vec3f> axis;
    for (int i = 0; i < 60; ++i) axis.emplace_back(0.01f * float(i) + 1.0f, 2.0f, 3.0f);
    Cloud c;
    c.points = axis;
    const json keep = {{"radius_m", 0.1}, {"undefined", "keep"}};
    const Cloud ours = run("normals", keep, c), pcl = run("normals_pcl", keep, c);
    ASSERT_EQ(ours.size(), 60u);
    ASSERT_EQ(pcl.size(), 60u);
    for (size_t i = 0; i < 60; ++i) {
        EXPECT_FALSE(pcl.normals[i].allFinite()) << i;  // PCL's own 0 / 0
        EXPECT_FALSE(ours.normals[i].allFinite()) << i;
    }
    const Vec3f dir = Vec3f(0.3f, -0.5f, 0.8f).normalized();
    std::vector<Vec3f> pts;
    for (int i = 0; i < 60; ++i) pts.push_back(Vec3f(1, 2, 3) + dir * (0.01f * float(i)));
    const auto out = normals::estimate(pts, 0.1, Vec3f::Zero(), 1);
    for (size_t i = 0; i < pts.size(); ++i) {
        const Twin t = twin(pts, i, 0.1, Vec3f::Zero());
        ASSERT_GE(t.neighbours, 3u);
        EXPECT_LT(t.l[1] / (t.l[0] + t.l[1] + t.l[2]), 1e-6);  // the twin sees a line
        if (out.normals[i].allFinite()) {
            EXPECT_NEAR(out.normals[i].norm(), 1.0f, 1e-5f);
        }
        EXPECT_LT(out.curvature[i], 1e-4f);
    }
}

TEST(NormalsKernel, FewerThanThreeNeighboursAndTheStrictRadius) {
    // r = 0.5 (r^2 = 0.25 exactly): (0.5, 0, 0) and (0, 0.5, 0) are at float squared distance
    // exactly r^2 from the origin, so not its neighbours: the origin has itself and (0, 0, 0.3).
    std::vector<Vec3f> pts = {{0, 0, 0}, {0.5f, 0, 0}, {0, 0.5f, 0}, {0, 0, 0.3f}};
    pts.emplace_back(10, 10, 10);  // alone
    auto out = normals::estimate(pts, 0.5, Vec3f(0, 0, 5), 1);
    for (size_t i = 0; i < pts.size(); ++i) {
        EXPECT_FALSE(out.normals[i].allFinite()) << i;
        EXPECT_TRUE(std::isnan(out.curvature[i])) << i;
    }
    expect_twin_agreement(pts, 0.5, Vec3f(0, 0, 5), 1e-4, "strict radius");
    // A hair larger (float(r^2) > 0.25): the origin has the four first points.
    out = normals::estimate(pts, 0.5000001, Vec3f(0, 0, 5), 1);
    ASSERT_GT(static_cast<float>(0.5000001 * 0.5000001), 0.25f);
    EXPECT_TRUE(out.normals[0].allFinite());
    EXPECT_FALSE(out.normals[4].allFinite());
    expect_twin_agreement(pts, 0.5000001, Vec3f(0, 0, 5), 1e-5, "strict radius, wider");
    // Three points make a defined normal: the triangle's.
    const std::vector<Vec3f> tri = {{0, 0, 1}, {0.1f, 0, 1}, {0, 0.1f, 1.05f}};
    const auto t = normals::estimate(tri, 0.5, Vec3f::Zero(), 1);
    for (int i = 0; i < 3; ++i)
        EXPECT_LT(angle(d(t.normals[size_t(i)]), -Vec3d(0, -0.05, 0.1).normalized()), 1e-5);
    expect_twin_agreement(tri, 0.5, Vec3f::Zero(), 1e-5, "triangle");
}

TEST(NormalsKernel, Duplicates) {
    // Four coincident points far from the rest: PCL's 0 / 0 normal (NaN) and curvature 0.
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f);
    std::vector<Vec3f> pts;
    for (int i = 0; i < 800; ++i) {  // each point of a plane three times
        const Vec3f p(u(rng), u(rng), 2.0f);
        for (int k = 0; k < 3; ++k) pts.push_back(p);
    }
    for (int k = 0; k < 4; ++k) pts.emplace_back(5, 5, 5);
    EXPECT_GT(expect_twin_agreement(pts, 0.2, Vec3f::Zero(), 1e-4, "duplicates"), 2300u);
    const auto out = normals::estimate(pts, 0.2, Vec3f::Zero(), 1);
    for (size_t i = pts.size() - 4; i < pts.size(); ++i) {
        EXPECT_FALSE(out.normals[i].allFinite());
        EXPECT_EQ(out.curvature[i], 0.0f);
    }
}

TEST(NormalsKernel, StageDropsOrKeepsUndefinedNormals) {
    Cloud c;
    for (int i = 0; i < 20; ++i)
        for (int j = 0; j < 20; ++j) c.points.emplace_back(0.01f * i, 0.01f * j, 1.0f);
    c.points.emplace_back(5, 5, 5);  // no neighbour
    const float nan = std::numeric_limits<float>::quiet_NaN();
    c.points.emplace_back(nan, 0, 0);  // non-finite: dropped either way
    double dropped = 0;
    const Cloud drop = run("normals", {{"radius_m", 0.05}}, c, 1, &dropped);
    EXPECT_EQ(drop.size(), 400u);
    EXPECT_EQ(dropped, 2.0);
    for (const auto& n : drop.normals) EXPECT_LT(angle(d(n), Vec3d(0, 0, -1)), 1e-6);
    const Cloud keep = run("normals", {{"radius_m", 0.05}, {"undefined", "keep"}}, c, 1, &dropped);
    ASSERT_EQ(keep.size(), 401u);
    EXPECT_EQ(dropped, 1.0);
    EXPECT_FALSE(keep.normals[400].allFinite());
}

}  // namespace
}  // namespace pcb
