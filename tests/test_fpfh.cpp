// Our FPFH kernel (kernels/fpfh, method `fpfh`) against two independent references: the naive
// twin (tests/fpfh_naive.hpp: PCL's code retyped, brute-force neighbours) and PCL itself
// (`fpfh_pcl`), on crops of a raw 640x480 room_scan view and of a lidar_street scan; the fast pair
// loop against PCL's maths pair by pair; thread independence; SPFHs shared between calls.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>

#include "core/registry.hpp"
#include "kernels/fpfh/fpfh_kernel.hpp"
#include "methods/descriptors/describe_util.hpp"
#include "tests/fpfh_naive.hpp"
#include "tests/kernel_crops.hpp"

namespace pcb {
namespace {

Features run(const std::string& method, const Cloud& c, const Keypoints& kp, double r,
             double normal_r, int threads = 1) {
    const MethodInfo& info = *Registry::get().method(method);
    Context ctx;
    ctx.threads = threads;
    return info
        .make_descriptor(
            resolve_params(info.params, {{"radius_m", r}, {"normal_radius_m", normal_r}}, "test"))
        ->describe(c, kp, ctx);
}

// Largest bin difference of each row (rows NaN in both count as equal; NaN in one as infinite).
std::vector<double> row_diffs(const std::vector<float>& a, const std::vector<float>& b) {
    std::vector<double> out(a.size() / 33, 0.0);
    for (size_t r = 0; r < out.size(); ++r)
        for (size_t k = 0; k < 33; ++k) {
            const float x = a[r * 33 + k], y = b[r * 33 + k];
            if (std::isnan(x) && std::isnan(y)) continue;
            out[r] = std::max(out[r],
                              std::isnan(x) != std::isnan(y) ? INFINITY : double(std::fabs(x - y)));
        }
    return out;
}

double fraction_within(const std::vector<double>& d, double tol) {
    return double(std::count_if(d.begin(), d.end(), [&](double x) { return x <= tol; })) /
           double(d.size());
}

using test::crop;

Keypoints random_keypoints(const Cloud& c, size_t n, uint64_t seed) {
    std::vector<size_t> idx(c.size());
    for (size_t i = 0; i < idx.size(); ++i) idx[i] = i;
    std::mt19937_64 rng(seed);
    std::shuffle(idx.begin(), idx.end(), rng);
    Keypoints kp;
    for (size_t k = 0; k < n && k < idx.size(); ++k) {
        kp.points.push_back(c.points[idx[k]]);
        kp.source_index.push_back(static_cast<int64_t>(idx[k]));
        kp.response.push_back(0.0f);
    }
    return kp;
}

// The naive twin on the adapter's surface (finite points with a defined unit normal), NaN rows
// (none or only zero-distance neighbours) as the adapter gives them.
std::vector<float> twin(const Cloud& c, const Keypoints& kp, double r, double normal_r) {
    const auto normals = unit_normals(c, normal_r, 2);
    std::vector<Vec3f> pts, nrm;
    for (size_t i = 0; i < c.size(); ++i)
        if (c.points[i].allFinite() && normals[i].allFinite())
            pts.push_back(c.points[i]), nrm.push_back(normals[i]);
    std::vector<float> out = test::naive_fpfh(pts, nrm, kp.points, r);
    for (size_t k = 0; k < kp.size(); ++k) {
        bool zero = true;
        for (size_t b = 0; b < 33; ++b) zero = zero && out[k * 33 + b] == 0.0f;
        const int64_t s = kp.source_index[k];
        if (zero || (s >= 0 && !normals[size_t(s)].allFinite()))
            std::fill_n(out.begin() + std::ptrdiff_t(k * 33), 33, NAN);
    }
    return out;
}

Cloud room_view_crop() { return test::room_view_crop(0.25); }

void expect_agreement(const Cloud& c, double r, double normal_r, size_t keypoints,
                      const char* what) {
    const Keypoints kp = random_keypoints(c, keypoints, 5);
    const Features ours = run("fpfh", c, kp, r, normal_r);
    const Features pcl = run("fpfh_pcl", c, kp, r, normal_r);
    const std::vector<float> naive = twin(c, kp, r, normal_r);
    const auto vs_twin = row_diffs(ours.data, naive), vs_pcl = row_diffs(ours.data, pcl.data);
    const double worst_twin = *std::max_element(vs_twin.begin(), vs_twin.end()),
                 worst_pcl = *std::max_element(vs_pcl.begin(), vs_pcl.end());
    std::printf("%s: %zu points, %zu keypoints: largest bin difference %.3g vs twin, %.3g vs PCL\n",
                what, c.size(), kp.size(), worst_twin, worst_pcl);
    EXPECT_GE(fraction_within(vs_twin, 1e-3), 0.999) << what;
    EXPECT_GE(fraction_within(vs_pcl, 1e-3), 0.999) << what;
    // Rows are defined alike (NaN where PCL has none).
    for (size_t k = 0; k < kp.size(); ++k)
        EXPECT_EQ(std::isnan(ours.data[k * 33]), std::isnan(pcl.data[k * 33])) << what << " " << k;
    size_t defined = 0;
    for (size_t k = 0; k < kp.size(); ++k) defined += !std::isnan(ours.data[k * 33]);
    EXPECT_GT(defined, keypoints * 9 / 10) << what;
}

TEST(Fpfh, AgreesWithTwinAndPclOnARawRoomViewCrop) {
    expect_agreement(room_view_crop(), 0.1, 0.05, 60, "room_scan 640x480 crop");
}

TEST(Fpfh, AgreesWithTwinAndPclOnALidarScanCrop) {
    expect_agreement(test::lidar_crop(4.0), 2.0, 0.9, 40, "lidar_street crop");
}

TEST(Fpfh, FastAtan2IsWithinItsMargin) {
    // The fast loop trusts its f1 bin when it lies 2e-4 of a bin (1.1e-4 rad) from an edge: the
    // polynomial must be well inside that.
    double worst = 0;
    for (int a = 0; a < 200000; ++a) {
        const double t = -M_PI + 2 * M_PI * a / 200000.0;
        for (const float scale : {1e-3f, 1.0f, 7.0f}) {
            const float x = scale * float(std::cos(t)), y = scale * float(std::sin(t));
            worst = std::max(worst, std::fabs(double(fpfh::detail::fast_atan2(y, x)) -
                                              std::atan2(double(y), double(x))));
        }
    }
    std::printf("fast_atan2: largest error %.3g rad\n", worst);
    EXPECT_LT(worst, 2e-5);
}

TEST(Fpfh, FastPairCodesEqualPclMathsPairByPair) {
    std::mt19937_64 rng(11);
    std::normal_distribution<float> g(0.0f, 1.0f);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f);
    auto unit = [&] {
        Vec3f v(g(rng), g(rng), g(rng));
        return Vec3f(v / v.norm());
    };
    const size_t m = 200000;
    std::vector<float> bx(m), by(m), bz(m), bnx(m), bny(m), bnz(m);
    std::vector<Vec3f> q(m), qn(m);
    const Vec3f p(0.1f, -0.2f, 0.3f), n = unit();
    const Vec3f e1 = n.unitOrthogonal(), e2 = n.cross(e1);
    for (size_t i = 0; i < m; ++i) {
        switch (i % 4) {
            case 0:
                q[i] = p + 0.5f * Vec3f(u(rng), u(rng), u(rng)), qn[i] = unit();
                break;
            case 1:  // near-planar: both normals almost n, the pair in the plane
                q[i] = p + 0.3f * (u(rng) * e1 + u(rng) * e2) + 1e-4f * u(rng) * n;
                qn[i] = Vec3f(n + 1e-3f * Vec3f(u(rng), u(rng), u(rng))).normalized();
                break;
            case 2:
                q[i] = p + 0.3f * (u(rng) * e1 + u(rng) * e2), qn[i] = n;
                break;  // planar
            default:
                q[i] = p, qn[i] = unit();
                break;  // coincident: degenerate
        }
        bx[i] = q[i].x(), by[i] = q[i].y(), bz[i] = q[i].z();
        bnx[i] = qn[i].x(), bny[i] = qn[i].y(), bnz[i] = qn[i].z();
    }
    std::vector<uint32_t> code(m);
    const float r2 = 0.6f * 0.6f;
    const float pp[3] = {p.x(), p.y(), p.z()}, nn[3] = {n.x(), n.y(), n.z()};
    fpfh::detail::pair_codes(pp, nn, r2, m, bx.data(), by.data(), bz.data(), bnx.data(), bny.data(),
                             bnz.data(), code.data());
    size_t exact = 0, checked = 0, out = 0, exact_general = 0;
    const float d_pi = 1.0f / (2.0f * static_cast<float>(M_PI));
    for (size_t i = 0; i < m; ++i) {
        float s = 0;
        for (int a = 0; a < 3; ++a) s += (p[a] - q[i][a]) * (p[a] - q[i][a]);
        ASSERT_EQ(code[i] == fpfh::detail::kOut, !(s < r2)) << i;
        if (code[i] == fpfh::detail::kOut) {
            ++out;
            continue;
        }
        if (code[i] == fpfh::detail::kExact) {
            ++exact;
            exact_general += i % 4 < 2;  // neither coincident nor an exact plane
            continue;
        }
        float f[4];
        ASSERT_TRUE(test::pcl_pair_features(
            Eigen::Vector4f(p.x(), p.y(), p.z(), 1), Eigen::Vector4f(n.x(), n.y(), n.z(), 0),
            Eigen::Vector4f(q[i].x(), q[i].y(), q[i].z(), 1),
            Eigen::Vector4f(qn[i].x(), qn[i].y(), qn[i].z(), 0), f[0], f[1], f[2], f[3]))
            << i;
        auto bin = [](double t) { return std::min(10, std::max(0, int(std::floor(t)))); };
        const uint32_t want = uint32_t(bin(11 * ((f[0] + M_PI) * d_pi))) |
                              uint32_t(11 + bin(11 * ((f[1] + 1.0) * 0.5))) << 8 |
                              uint32_t(22 + bin(11 * ((f[2] + 1.0) * 0.5))) << 16;
        ASSERT_EQ(code[i], want) << "pair " << i;
        ++checked;
    }
    std::printf(
        "pair codes: %zu equal to PCL's bins, %zu sent to the exact path (%zu neither "
        "coincident nor on an exact plane), %zu out\n",
        checked, exact, exact_general, out);
    // Coincident pairs and exact planes (equal normals: an acos tie) take the exact path; of the
    // others, few.
    EXPECT_GE(exact, m / 4);
    EXPECT_LT(exact_general, m / 200);
    EXPECT_GT(checked, m / 3);
}

TEST(Fpfh, ResultDoesNotDependOnThreadsOrOnSharedSpfhs) {
    const Cloud c = room_view_crop();
    const Keypoints all = random_keypoints(c, 80, 9);
    Keypoints first, second;
    for (size_t k = 0; k < all.size(); ++k) {
        Keypoints& to = k < 40 ? first : second;
        to.points.push_back(all.points[k]);
        to.source_index.push_back(all.source_index[k]);
        to.response.push_back(0.0f);
    }
    // A cloud of its own (a one-ulp nudge of one point) so that no earlier test shared SPFHs.
    Cloud own = c;
    own.points.back().x() = std::nextafter(own.points.back().x(), 1e9f);
    const Features a = run("fpfh", own, first, 0.1, 0.05, 1);   // fresh
    const Features b = run("fpfh", own, second, 0.1, 0.05, 2);  // partly shared with a
    const Features ab = run("fpfh", own, all, 0.1, 0.05, 3);    // all shared
    // The kernel alone, a table of its own each time, at 1 and 3 threads.
    const auto normals = unit_normals(own, 0.05, 1);
    std::vector<Vec3f> pts, nrm;
    for (size_t i = 0; i < own.size(); ++i)
        if (normals[i].allFinite()) pts.push_back(own.points[i]), nrm.push_back(normals[i]);
    fpfh::SpfhTable t1(pts, nrm, 0.1), t3(pts, nrm, 0.1);
    const std::vector<float> k1 = fpfh::describe(t1, all.points, 1),
                             k3 = fpfh::describe(t3, all.points, 3);
    EXPECT_EQ(t1.computed(), t3.computed());
    ASSERT_EQ(ab.data.size(), 80u * 33);
    size_t defined = 0;
    for (size_t k = 0; k < 80; ++k) {
        defined += !std::isnan(ab.data[k * 33]);
        for (size_t d = 0; d < 33; ++d) {
            const float want = (k < 40 ? a : b).data[(k % 40) * 33 + d];
            const float got = ab.data[k * 33 + d];
            EXPECT_EQ(std::memcmp(&want, &got, 4), 0) << k << " " << d;
            if (std::isnan(got)) continue;  // the adapter's NaN rows: zeros in the kernel
            EXPECT_EQ(std::memcmp(&k1[k * 33 + d], &got, 4), 0) << k << " " << d;
            EXPECT_EQ(std::memcmp(&k3[k * 33 + d], &got, 4), 0) << k << " " << d;
        }
    }
    EXPECT_GT(defined, 70u);
}

TEST(Fpfh, AgreesWithTheTwinOnAnExactPlane) {
    // Equal normals everywhere: every pair is an acos tie (PCL keeps the given order), the case
    // the fast loop hands to PCL's maths.
    Cloud c;
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<float> u(0.0f, 0.3f);
    for (int i = 0; i < 1500; ++i) c.points.emplace_back(u(rng), u(rng), 0.0f);
    c.normals.assign(c.size(), Vec3f(0.0f, 0.0f, 1.0f));
    const Keypoints kp = random_keypoints(c, 30, 2);
    const Features ours = run("fpfh", c, kp, 0.06, 0.03);
    const auto d = row_diffs(ours.data, twin(c, kp, 0.06, 0.03));
    EXPECT_EQ(fraction_within(d, 1e-3), 1.0);
}

TEST(Fpfh, UndefinedRowsAreNan) {
    // A plane patch of 20x20 points, one far away point, a duplicated point.
    Cloud c;
    for (int i = 0; i < 20; ++i)
        for (int j = 0; j < 20; ++j) c.points.emplace_back(0.01f * i, 0.01f * j, 0.0f);
    c.points.emplace_back(5.0f, 5.0f, 5.0f);  // alone: no normal (fewer than 3 neighbours)
    c.points.push_back(c.points[210]);        // a duplicate inside the patch
    Keypoints kp;
    auto add = [&](const Vec3f& p, int64_t s) {
        kp.points.push_back(p), kp.source_index.push_back(s), kp.response.push_back(0.0f);
    };
    add(c.points[210], 210);            // defined
    add(c.points[400], 400);            // no normal: NaN
    add(Vec3f(-3.0f, 0.0f, 0.0f), -1);  // no neighbour within r: NaN
    add(Vec3f(NAN, 0.0f, 0.0f), -1);    // not finite: NaN
    const Features f = run("fpfh", c, kp, 0.05, 0.03);
    const Features pcl = run("fpfh_pcl", c, kp, 0.05, 0.03);
    EXPECT_FALSE(std::isnan(f.data[0]));
    for (size_t k = 1; k < 4; ++k) EXPECT_TRUE(std::isnan(f.data[k * 33])) << k;
    const auto d = row_diffs(f.data, pcl.data);
    for (size_t k = 0; k < 4; ++k) EXPECT_LE(d[k], 1e-3) << k;
}

}  // namespace
}  // namespace pcb
