// Our Harris3D kernel (kernels/harris, method `harris3d`) against two independent references: a
// naive twin (brute-force neighbours, the mean of n n^T in double, the responses in double) and
// PCL itself (`harris3d_pcl`), on crops of a raw 640x480 room_scan view and of a lidar_street
// scan: every covariance, every response, and the keypoints after non-maximum suppression (a
// keypoint only one of the two keeps must be a near tie with a neighbour, by float rounding).
// Also: thread independence, the shared covariances, an analytic corner.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <set>

#include "core/registry.hpp"
#include "kernels/harris/harris_kernel.hpp"
#include "methods/common/normals.hpp"
#include "tests/kernel_crops.hpp"

namespace pcb {
namespace {

Keypoints detect(const std::string& method, const Cloud& c, const json& params, int threads = 1) {
    const MethodInfo& info = *Registry::get().method(method);
    Context ctx;
    ctx.threads = threads;
    return info.make_detector(resolve_params(info.params, params, "test"))->detect(c, ctx);
}

struct TwinPoint {
    double c[6];  // xx xy xz yy yz zz
    size_t neighbours;
};

// Brute force: the finite points with float d2 < float(r^2) (FLANN's test), n n^T of the finite
// normals summed in double.
std::vector<TwinPoint> twin(const std::vector<Vec3f>& pts, const std::vector<Vec3f>& nrm,
                            double r) {
    const float r2 = static_cast<float>(r * r);
    std::vector<TwinPoint> out(pts.size());
    for (size_t i = 0; i < pts.size(); ++i) {
        TwinPoint t{{0, 0, 0, 0, 0, 0}, 0};
        size_t count = 0;
        for (size_t j = 0; j < pts.size(); ++j) {
            const float dx = pts[j].x() - pts[i].x(), dy = pts[j].y() - pts[i].y(),
                        dz = pts[j].z() - pts[i].z();
            if (!(dx * dx + dy * dy + dz * dz < r2)) continue;
            ++t.neighbours;
            if (!nrm[j].allFinite()) continue;
            const double a = nrm[j].x(), b = nrm[j].y(), c = nrm[j].z();
            t.c[0] += a * a, t.c[1] += a * b, t.c[2] += a * c;
            t.c[3] += b * b, t.c[4] += b * c, t.c[5] += c * c;
            ++count;
        }
        for (double& v : t.c) v = count ? v / double(count) : 0.0;
        out[i] = t;
    }
    return out;
}

double det(const double* c) {
    return c[0] * c[3] * c[5] + 2 * c[1] * c[2] * c[4] - c[2] * c[2] * c[3] - c[1] * c[1] * c[5] -
           c[4] * c[4] * c[0];
}

double twin_response(const double* c, const std::string& which) {
    const double tr = c[0] + c[3] + c[5];
    if (tr == 0) return 0;
    if (which == "harris") return 0.04 + det(c) - 0.04 * tr * tr;
    if (which == "noble") return det(c) / tr;
    if (which == "lowe") return det(c) / (tr * tr);
    // tomasi: the smallest eigenvalue, by Eigen's iterative solver in double.
    Eigen::Matrix3d m;
    m << c[0], c[1], c[2], c[1], c[3], c[4], c[2], c[4], c[5];
    return Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(m, Eigen::EigenvaluesOnly)
        .eigenvalues()(0);
}

// The bound on PCL's float tomasi error (sqrt of float epsilon): see the kernel's header.
constexpr double kTomasiPcl = 3.5e-4;

// The fraction of entries of `d` at most `tol`.
double fraction_within(const std::vector<double>& d, double tol) {
    return double(std::count_if(d.begin(), d.end(), [&](double x) { return x <= tol; })) /
           double(d.size());
}

// Every point's response from a detector run without suppression and threshold, by input index.
std::vector<double> all_responses(const std::string& method, const Cloud& c,
                                  const std::string& response, double r) {
    const Keypoints kp = detect(method, c,
                                {{"response", response},
                                 {"radius_m", r},
                                 {"threshold", -1e30},
                                 {"non_max_suppression", false}});
    std::vector<double> out(c.size(), NAN);
    for (size_t k = 0; k < kp.size(); ++k) out[size_t(kp.source_index[k])] = kp.response[k];
    return out;
}

void expect_agreement(const Cloud& c, double r, const char* what) {
    ASSERT_TRUE(c.has_normals());
    // The twin on the surface the detectors see (the crop's own normals).
    const std::vector<TwinPoint> t = twin(c.points, c.normals, r);
    const harris::Surface s(c.points, c.normals, r, 2);
    double worst_cov = 0;
    for (size_t i = 0; i < c.size(); ++i) {
        float ours[6];
        s.covariance(i, ours);
        for (int k = 0; k < 6; ++k) worst_cov = std::max(worst_cov, std::fabs(ours[k] - t[i].c[k]));
    }
    std::printf("%s: %zu points, r = %.2f: largest covariance difference vs twin %.3g\n", what,
                c.size(), r, worst_cov);
    EXPECT_LT(worst_cov, 1e-5) << what;
    for (const std::string response : {"harris", "noble", "lowe", "tomasi"}) {
        SCOPED_TRACE(response);
        const std::vector<double> ours = all_responses("harris3d", c, response, r),
                                  pcl = all_responses("harris3d_pcl", c, response, r);
        std::vector<double> vs_twin(c.size()), vs_pcl(c.size());
        double top = 0;
        for (size_t i = 0; i < c.size(); ++i) {
            vs_twin[i] = std::fabs(ours[i] - twin_response(t[i].c, response));
            vs_pcl[i] = std::fabs(ours[i] - pcl[i]);
            top = std::max(top, std::fabs(pcl[i]));
        }
        const double worst_twin = *std::max_element(vs_twin.begin(), vs_twin.end()),
                     worst_pcl = *std::max_element(vs_pcl.begin(), vs_pcl.end());
        std::printf(
            "  %s: largest response %.3g; difference %.3g vs twin (%.5f within 1e-6), %.3g vs PCL "
            "(%.5f within 1e-6)\n",
            response.c_str(), top, worst_twin, fraction_within(vs_twin, 1e-6), worst_pcl,
            fraction_within(vs_pcl, 1e-6));
        EXPECT_LT(worst_twin, 1e-6) << what;
        if (response != "tomasi") {
            // PCL and ours run the same float formulas on covariances that differ by rounding.
            EXPECT_LT(worst_pcl, 1e-6) << what;
        } else {
            // PCL's eigen33 in float: within sqrt(float eps) ~ 3.5e-4 (a near double or triple
            // root: planes, and corners of three alike faces, lose that much to the cubic).
            EXPECT_LT(worst_pcl, kTomasiPcl) << what;
        }

        // Non-maximum suppression: the same keypoints, except near ties: a point kept by one and
        // not the other has a neighbour within r whose response is within 2e-6 of its own (PCL's
        // responses, which differ from ours by float rounding of the sums).
        const json p = {{"response", response}, {"radius_m", r}, {"threshold", 0.0}};
        const Keypoints a = detect("harris3d", c, p), b = detect("harris3d_pcl", c, p);
        // Above the noise floor: PCL's float rounding of tr C ~ 1 in harris (~1e-8), its
        // float eigen33 in tomasi (< 3.5e-4) make the suppression on flat parts arbitrary.
        const double floor = response == "tomasi" ? 1e-3 : 1e-6;
        std::set<int64_t> sa, sb;
        for (size_t k = 0; k < a.size(); ++k)
            if (a.response[k] >= floor) sa.insert(a.source_index[k]);
        for (size_t k = 0; k < b.size(); ++k)
            if (b.response[k] >= floor) sb.insert(b.source_index[k]);
        std::vector<int64_t> only;
        std::set_symmetric_difference(sa.begin(), sa.end(), sb.begin(), sb.end(),
                                      std::back_inserter(only));
        const float r2 = static_cast<float>(r * r);
        const double tie_within = response == "tomasi" ? 2 * kTomasiPcl : 2e-6;
        for (const int64_t i : only) {
            bool tie = false;
            for (size_t j = 0; j < c.size() && !tie; ++j)
                tie = j != size_t(i) && (c.points[j] - c.points[size_t(i)]).squaredNorm() < r2 &&
                      std::fabs(pcl[j] - pcl[size_t(i)]) < tie_within;
            EXPECT_TRUE(tie) << what << ": keypoint " << i << " kept by "
                             << (sa.count(i) ? "ours" : "PCL") << " only is not a near tie";
        }
        std::printf("  %s: %zu keypoints ours, %zu PCL's, %zu kept by one only\n", response.c_str(),
                    sa.size(), sb.size(), only.size());
        EXPECT_LE(double(only.size()), 0.001 * double(std::max(sa.size(), sb.size())) + 1) << what;
        EXPECT_GE(sa.size(), 1u) << what;
        // The fixed-count protocol's view: the 100 strongest keypoints of each (threshold 0).
        const auto strongest = [](const Keypoints& k) {
            std::vector<size_t> o(k.size());
            for (size_t i = 0; i < o.size(); ++i) o[i] = i;
            std::stable_sort(o.begin(), o.end(),
                             [&](size_t x, size_t y) { return k.response[x] > k.response[y]; });
            std::set<int64_t> out;
            for (size_t i = 0; i < o.size() && i < 100; ++i) out.insert(k.source_index[o[i]]);
            return out;
        };
        const std::set<int64_t> ta = strongest(a), tb = strongest(b);
        std::vector<int64_t> both;
        std::set_intersection(ta.begin(), ta.end(), tb.begin(), tb.end(), std::back_inserter(both));
        // Printed, not asserted: beyond the few true corners a crop holds, the 100 strongest
        // are maxima of the rounding noise on flat parts, which differs between the two.
        std::printf("  %s: the 100 strongest: %zu in common\n", response.c_str(), both.size());
    }
}

// The crop with the normals the reproductions give it (PCL's at 0.1 m / 0.9 m), carried by the
// cloud so that both detectors use the same ones.
Cloud with_normals(Cloud c, double normal_r) {
    c.normals = estimate_normals(c, NormalOptions{normal_r}, 2);
    return c;
}

// The raw 640x480 room_scan view 0 within `radius` of its point nearest (-0.5, 0.75, 2.1) m in the
// camera frame, where furniture meets the floor: the strongest responses of the view lie there.
Cloud room_corner_crop(double radius) {
    const DatasetInfo& room = *Registry::get().dataset("room_scan");
    const Params p = resolve_params(room.params, {{"image_scale", 1.0}}, "test");
    const Cloud view = room.make(p, room.items(p).front(), 1).input;
    EXPECT_GT(view.size(), 250000u);
    const Vec3f at(-0.5f, 0.75f, 2.1f);
    size_t centre = 0;
    for (size_t i = 0; i < view.size(); ++i)
        if (view.points[i].allFinite() &&
            (view.points[i] - at).norm() < (view.points[centre] - at).norm())
            centre = i;
    return test::crop(view, centre, radius);
}

TEST(HarrisKernel, AgreesWithTwinAndPclOnARawRoomViewCrop) {
    const Cloud c = with_normals(room_corner_crop(0.35), 0.1);
    expect_agreement(c, 0.05, "room_scan 640x480 crop");
    expect_agreement(c, 0.1, "room_scan 640x480 crop");
}

TEST(HarrisKernel, AgreesWithTwinAndPclOnALidarScanCrop) {
    expect_agreement(with_normals(test::lidar_crop(4.0), 0.9), 0.9, "lidar_street crop");
}

TEST(HarrisKernel, ResultDoesNotDependOnThreadsOrOnSharedCovariances) {
    const Cloud c = with_normals(room_corner_crop(0.3), 0.1);
    for (const char* response : {"harris", "tomasi", "curvature"}) {
        // Threshold -1: the maxima of the flat parts too, where rounding decides (many).
        const json p = {{"response", response}, {"radius_m", 0.05}, {"threshold", -1.0}};
        const Keypoints one = detect("harris3d", c, p, 1);
        ASSERT_GT(one.size(), 10u);
        for (const int threads : {1, 2, 3}) {  // the second and third calls reuse the memo
            const Keypoints k = detect("harris3d", c, p, threads);
            EXPECT_EQ(k.source_index, one.source_index) << response << " " << threads;
            EXPECT_EQ(k.response, one.response) << response << " " << threads;
        }
        // A fresh Surface (no memo) gives the same responses bit for bit.
        const harris::Surface s(c.points, c.normals, 0.05, 3);
        if (std::string(response) == "tomasi") {
            const std::vector<float> r = s.response(harris::Response::tomasi);
            for (size_t k = 0; k < one.size(); ++k)
                EXPECT_EQ(r[size_t(one.source_index[k])], one.response[k]);
        }
    }
    // The covariances themselves at 1 and 3 threads, each Surface built afresh (the calls above
    // share the memo's): every response of every point, and the suppression, bit for bit.
    const harris::Surface s1(c.points, c.normals, 0.05, 1), s3(c.points, c.normals, 0.05, 3);
    for (const auto w : {harris::Response::harris, harris::Response::noble, harris::Response::lowe,
                         harris::Response::tomasi}) {
        const std::vector<float> a = s1.response(w), b = s3.response(w);
        ASSERT_EQ(a.size(), b.size());
        EXPECT_EQ(0, std::memcmp(a.data(), b.data(), a.size() * sizeof(float)));
        EXPECT_EQ(s1.local_maxima(a, -1.0f, 1), s3.local_maxima(b, -1.0f, 3));
    }
}

// Three orthogonal unit normals, equally many: C = I/3, det = 1/27, trace 1: harris = 1/27,
// noble = lowe = 1/27, tomasi = 1/3. A plane (one normal): all 0 but harris = 0.04 - 0.04 = 0.
TEST(HarrisKernel, AnalyticCornerAndPlane) {
    std::vector<Vec3f> pts, nrm;
    for (int k = 0; k < 3; ++k)
        for (int i = 0; i < 4; ++i) {
            pts.push_back(Vec3f(0.01f * float(i), 0.01f * float(k), 0.0f));
            Vec3f n = Vec3f::Zero();
            n[k] = 1;
            nrm.push_back(n);
        }
    pts.push_back(Vec3f(5, 5, 5));  // alone: its own normal only, a plane
    nrm.push_back(Vec3f(0, 0, 1));
    pts.push_back(Vec3f(NAN, 0, 0));  // not finite: response 0, never a keypoint
    nrm.push_back(Vec3f(0, 0, 1));
    const harris::Surface s(pts, nrm, 0.5, 1);
    const auto h = s.response(harris::Response::harris), n = s.response(harris::Response::noble),
               l = s.response(harris::Response::lowe), t = s.response(harris::Response::tomasi);
    for (size_t i = 0; i < 12; ++i) {
        EXPECT_NEAR(h[i], 1.0 / 27, 1e-6);
        EXPECT_NEAR(n[i], 1.0 / 27, 1e-6);
        EXPECT_NEAR(l[i], 1.0 / 27, 1e-6);
        EXPECT_NEAR(t[i], 1.0 / 3, 1e-6);
    }
    EXPECT_NEAR(h[12], 0.0, 1e-7);
    EXPECT_EQ(n[12], 0.0f);
    EXPECT_NEAR(t[12], 0.0, 1e-7);  // Eigen's closed form in double: ~1e-9 off
    EXPECT_EQ(h[13], 0.0f);
    // Equal responses all survive the suppression; the lone plane point is a maximum of its own
    // neighbourhood; the non-finite point never is.
    const auto kept = s.local_maxima(n, 0.0f, 1);
    EXPECT_EQ(kept.size(), 13u);
    EXPECT_EQ(kept.back(), 12u);
    EXPECT_TRUE(s.local_maxima(n, 0.01f, 1).size() == 12u);
}

}  // namespace
}  // namespace pcb
