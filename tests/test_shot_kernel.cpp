// Our SHOT kernel (kernels/shot, methods `shot` and `shot_color`) against two independent
// references: PCL itself (`shot_pcl`, `shot_color_pcl`: SHOTEstimationOMP and
// SHOTColorEstimationOMP) and a naive twin (brute-force neighbours in FLANN's sorted order, PCL's
// formulas written out again), on crops of a raw 640x480 room_scan view (coloured) and of a
// lidar_street scan: at least 99.9 % of the rows within 1e-3 in their largest value difference,
// the same undefined (NaN) rows. Also: threads, the frame radius, small neighbourhoods, CIELab.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>

#include "core/registry.hpp"
#include "kernels/shot/shot_kernel.hpp"
#include "methods/common/normals.hpp"
#include "tests/kernel_crops.hpp"

namespace pcb {
namespace {

Features run_descriptor(const std::string& method, const Cloud& c, const Keypoints& kp,
                        const json& params, int threads = 1) {
    const MethodInfo& info = *Registry::get().method(method);
    Context ctx;
    ctx.threads = threads;
    return info.make_descriptor(resolve_params(info.params, params, "test"))->describe(c, kp, ctx);
}

// ---- The naive twin: PCL 1.13's getLocalRF and interpolate*Channel, brute-force neighbours. ----
struct Nb {
    size_t i;
    float d2;
};
std::vector<Nb> brute_neighbours(const std::vector<Vec3f>& pts, const Vec3f& q, double r) {
    const float r2 = static_cast<float>(r * r);
    std::vector<Nb> out;
    for (size_t i = 0; i < pts.size(); ++i) {
        const float dx = q.x() - pts[i].x(), dy = q.y() - pts[i].y(), dz = q.z() - pts[i].z();
        const float d2 = dx * dx + dy * dy + dz * dz;
        if (d2 < r2) out.push_back({i, d2});
    }
    std::sort(out.begin(), out.end(),
              [](const Nb& a, const Nb& b) { return a.d2 < b.d2 || (a.d2 == b.d2 && a.i < b.i); });
    return out;
}

bool twin_frame(const std::vector<Vec3f>& pts, const Vec3f& q, double r, Eigen::Matrix3f& rf) {
    std::vector<Eigen::Vector3d> v;
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    double sum = 0;
    for (const Nb& n : brute_neighbours(pts, q, r)) {
        if (pts[n.i] == q) continue;
        const Eigen::Vector3d e = (pts[n.i] - q).cast<double>();
        const double w = r - std::sqrt(static_cast<double>(n.d2));
        cov += w * (e * e.transpose());
        sum += w;
        v.push_back(e);
    }
    const int n = static_cast<int>(v.size());
    if (n < 5) return false;
    cov /= sum;
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(cov);
    if (!solver.eigenvalues().allFinite()) return false;
    Eigen::Vector3d axes[2] = {solver.eigenvectors().col(2), solver.eigenvectors().col(0)};
    for (auto& a : axes) {
        int plus = 0;
        for (const auto& e : v) plus += e.dot(a) >= 0;
        plus = 2 * plus - n;
        if (plus == 0) {
            for (int i = -2; i <= 2; ++i) plus += v[static_cast<size_t>(n / 2 - i)].dot(a) > 0;
            if (plus < 3) a = -a;
        } else if (plus < 0) {
            a = -a;
        }
    }
    rf.row(0) = axes[0].cast<float>().transpose();
    rf.row(2) = axes[1].cast<float>().transpose();
    rf.row(1) = rf.row(2).cross(rf.row(0));
    return true;
}

// One row of PCL's SHOT (shape, and colour when `lab` is given: normalised CIELab per point and
// of the query), NaN when undefined.
std::vector<float> twin_row(const std::vector<Vec3f>& pts, const std::vector<Vec3f>& nrm,
                            const std::vector<std::array<float, 3>>* lab,
                            const std::array<float, 3>& q_lab, const Vec3f& q, double r) {
    const int dim = lab ? shot::kColourDim : shot::kShapeDim;
    std::vector<float> row(static_cast<size_t>(dim), std::numeric_limits<float>::quiet_NaN());
    Eigen::Matrix3f rf;
    if (!twin_frame(pts, q, r, rf)) return row;
    const std::vector<Nb> nb = brute_neighbours(pts, q, r);
    if (nb.size() < 5) return row;
    std::fill(row.begin(), row.end(), 0.0f);
    const double r12 = r / 2, r34 = (r * 3) / 4, r14 = r / 4;
    const double pi = 3.1415926535897932384626433832795;
    for (const Nb& n : nb) {
        const double dist = std::sqrt(static_cast<double>(n.d2));
        if (std::abs(dist) < 1e-15) continue;
        const Vec3f d = pts[n.i] - q;
        double c = nrm[n.i].dot(rf.row(2).transpose());
        c = std::min(1.0, std::max(-1.0, c));
        double bins[2] = {((1.0 + c) * 10) / 2, 0.0};
        if (lab) {
            const auto& a = (*lab)[n.i];
            const float cd = (std::fabs(q_lab[0] - a[0]) +
                              ((std::fabs(q_lab[1] - a[1]) + std::fabs(q_lab[2] - a[2])) / 2)) /
                             3;
            bins[1] = std::min(1.0, std::max(0.0, double(cd))) * 30;
        }
        double x = d.dot(rf.row(0).transpose()), y = d.dot(rf.row(1).transpose()),
               z = d.dot(rf.row(2).transpose());
        if (std::abs(x) < 1e-30) x = 0;
        if (std::abs(y) < 1e-30) y = 0;
        if (std::abs(z) < 1e-30) z = 0;
        // Sector: the 8 azimuth sectors of 45 deg starting at -157.5 deg, then z > 0, then the
        // outer shell (PCL's bit arithmetic, written as it reads).
        const int bit4 = (y > 0) || (y == 0 && x < 0);
        const int bit3 = ((x > 0) || (x == 0 && y > 0)) ? !bit4 : bit4;
        int desc = ((bit4 << 3) + (bit3 << 2)) << 1;
        if (x * y > 0 || x == 0)
            desc += std::abs(x) >= std::abs(y) ? 0 : 4;
        else
            desc += std::abs(x) > std::abs(y) ? 4 : 0;
        desc += z > 0;
        desc += dist > r12 ? 2 : 0;
        for (int ch = 0; ch < (lab ? 2 : 1); ++ch) {
            const int nbins = ch == 0 ? 10 : 30;
            const int base = ch == 0 ? 0 : shot::kShapeDim;
            auto at = [&](int volume, int bin) -> float& {
                return row[static_cast<size_t>(base + volume * (nbins + 1) + bin)];
            };
            const int step = static_cast<int>(std::floor(bins[ch] + 0.5));
            const double frac = bins[ch] - step;
            double w = 1 - std::abs(frac);
            if (frac > 0)
                at(desc, (step + 1) % nbins) += static_cast<float>(frac);
            else
                at(desc, (step - 1 + nbins) % nbins) -= static_cast<float>(frac);
            if (dist > r12) {
                const double rd = (dist - r34) / r12;
                if (dist > r34) {
                    w += 1 - rd;
                } else {
                    w += 1 + rd;
                    at(desc - 2, step) -= static_cast<float>(rd);
                }
            } else {
                const double rd = (dist - r14) / r12;
                if (dist < r14) {
                    w += 1 + rd;
                } else {
                    w += 1 - rd;
                    at(desc + 2, step) += static_cast<float>(rd);
                }
            }
            const double incl = std::acos(std::min(1.0, std::max(-1.0, z / dist)));
            if (incl > pi / 2 || (std::abs(incl - pi / 2) < 1e-30 && z <= 0)) {
                const double id = (incl - 3 * pi / 4) / (pi / 2);
                if (incl > 3 * pi / 4) {
                    w += 1 - id;
                } else {
                    w += 1 + id;
                    at(desc + 1, step) -= static_cast<float>(id);
                }
            } else {
                const double id = (incl - pi / 4) / (pi / 2);
                if (incl < pi / 4) {
                    w += 1 + id;
                } else {
                    w += 1 - id;
                    at(desc - 1, step) += static_cast<float>(id);
                }
            }
            if (x != 0 || y != 0) {
                const double az = std::atan2(y, x);
                double ad = (az - (-7 * pi / 8 + (pi / 4) * (desc >> 2))) / (pi / 4);
                ad = std::max(-0.5, std::min(ad, 0.5));
                if (ad > 0) {
                    w += 1 - ad;
                    at((desc + 4) % 32, step) += static_cast<float>(ad);
                } else {
                    w += 1 + ad;
                    at((desc - 4 + 32) % 32, step) -= static_cast<float>(ad);
                }
            }
            at(desc, step) += static_cast<float>(w);
        }
    }
    double norm = 0;
    for (const float v : row) norm += v * v;
    norm = std::sqrt(norm);
    for (float& v : row) v /= static_cast<float>(norm);
    return row;
}

// ---- Comparisons. ----
struct Agreement {
    size_t rows = 0, nan_mismatch = 0, within = 0, tight = 0;  // within 1e-3, within 1e-5
    double worst = 0;
};

Agreement compare(const Features& a, const Features& b) {
    Agreement g;
    EXPECT_EQ(a.dim, b.dim);
    EXPECT_EQ(a.size(), b.size());
    for (size_t i = 0; i < a.size() && i < b.size(); ++i) {
        const float* x = a.row(i);
        const float* y = b.row(i);
        const bool nx = std::isnan(x[0]), ny = std::isnan(y[0]);
        if (nx || ny) {
            g.nan_mismatch += nx != ny;
            continue;
        }
        ++g.rows;
        double d = 0;
        for (int j = 0; j < a.dim; ++j) d = std::max(d, double(std::fabs(x[j] - y[j])));
        g.worst = std::max(g.worst, d);
        g.within += d <= 1e-3;
        g.tight += d <= 1e-5;
    }
    return g;
}

void expect_close(const Agreement& g, const char* what, size_t min_rows) {
    std::printf("%-44s rows %zu, within 1e-3: %zu (%.2f %%), largest difference %.2e\n", what,
                g.rows, g.within, 100.0 * double(g.within) / double(std::max<size_t>(1, g.rows)),
                g.worst);
    EXPECT_GE(g.rows, min_rows) << what << ": a comparison of too few rows";
    EXPECT_EQ(g.nan_mismatch, 0u) << what;
    EXPECT_GE(double(g.within), 0.999 * double(g.rows)) << what;
    // Rows agree to float rounding (~1e-6; 1e-3 is the bar for a neighbour across a bin
    // edge): a systematic error far below 1e-3 still fails here.
    EXPECT_GE(double(g.tight), 0.99 * double(g.rows)) << what << ": rows within 1e-5";
}

// Every `step`-th point as a keypoint (its source index), plus one keypoint off the cloud
// (source index -1, between two points and nearer the second: no tie for the nearest point).
Keypoints every(const Cloud& c, size_t step) {
    step = std::max<size_t>(1, step);
    Keypoints kp;
    for (size_t i = 0; i < c.size(); i += step) {
        kp.points.push_back(c.points[i]);
        kp.source_index.push_back(static_cast<int64_t>(i));
        kp.response.push_back(1.0f);
    }
    kp.points.push_back(0.3f * c.points[0] + 0.7f * c.points[1]);
    kp.source_index.push_back(-1);
    kp.response.push_back(1.0f);
    return kp;
}

Cloud with_normals(Cloud c, double normal_r) {
    c.normals = estimate_normals(c, NormalOptions{normal_r}, 2);
    for (auto& n : c.normals)
        if (n.allFinite() && n.norm() > 0) n.normalize();
    return c;
}

Features twin_features(const Cloud& c, const Keypoints& kp, double r, bool colour) {
    std::vector<Vec3f> pts, nrm;
    std::vector<std::array<float, 3>> lab;
    for (size_t i = 0; i < c.size(); ++i) {
        if (!c.points[i].allFinite() || !c.normals[i].allFinite()) continue;
        pts.push_back(c.points[i]), nrm.push_back(c.normals[i]);
        if (!colour) continue;
        std::array<float, 3> v;
        shot::rgb_to_lab(c.colors[i].r, c.colors[i].g, c.colors[i].b, v[0], v[1], v[2]);
        lab.push_back({v[0] / 100.0f, v[1] / 120.0f, v[2] / 120.0f});
    }
    Features f{"twin", colour ? shot::kColourDim : shot::kShapeDim, {}};
    for (size_t k = 0; k < kp.size(); ++k) {
        std::array<float, 3> q_lab{0, 0, 0};
        if (colour) {
            size_t near = 0;  // the source point, or the nearest surface point
            for (size_t i = 1; i < pts.size(); ++i)
                if ((pts[i] - kp.points[k]).squaredNorm() <
                    (pts[near] - kp.points[k]).squaredNorm())
                    near = i;
            q_lab = lab[near];
        }
        const auto row = twin_row(pts, nrm, colour ? &lab : nullptr, q_lab, kp.points[k], r);
        f.data.insert(f.data.end(), row.begin(), row.end());
    }
    return f;
}

void expect_agreement(const Cloud& c, const Keypoints& kp, double r, const char* where,
                      size_t min_rows) {
    const json p = {{"radius_m", r}};
    for (const bool colour : {false, true}) {
        if (colour && !c.has_colors()) continue;
        const std::string ours = colour ? "shot_color" : "shot";
        const Features a = run_descriptor(ours, c, kp, p);
        const Features pcl = run_descriptor(ours + "_pcl", c, kp, p);
        const Features twin = twin_features(c, kp, r, colour);
        const std::string w = std::string(where) + " " + ours;
        expect_close(compare(a, pcl), (w + " vs PCL").c_str(), min_rows);
        expect_close(compare(a, twin), (w + " vs twin").c_str(), min_rows);
    }
}

TEST(ShotKernel, AgreesWithPclAndTwinOnARawRoomViewCrop) {
    const Cloud c = with_normals(test::room_view_crop(0.3), 0.05);
    ASSERT_TRUE(c.has_colors());
    ASSERT_GT(c.size(), 10000u);
    expect_agreement(c, every(c, c.size() / 150), 0.1, "room_scan 640x480 crop r=0.1", 140);
}

TEST(ShotKernel, AgreesWithPclAndTwinOnALidarScanCrop) {
    const Cloud c = with_normals(test::lidar_crop(5.0), 0.9);
    ASSERT_GT(c.size(), 1000u);
    expect_agreement(c, every(c, std::max<size_t>(1, c.size() / 150)), 2.0, "lidar_street crop r=2",
                     140);
}

TEST(ShotKernel, ThreadsAndFrameRadius) {
    const Cloud c = with_normals(test::room_view_crop(0.2), 0.05);
    const Keypoints kp = every(c, c.size() / 60);
    for (const char* m : {"shot", "shot_color"}) {
        SCOPED_TRACE(m);
        const json p = {{"radius_m", 0.08}, {"lrf_radius_m", 0.05}};
        const Features one = run_descriptor(m, c, kp, p, 1);
        const Features three = run_descriptor(m, c, kp, p, 3);
        ASSERT_EQ(one.data.size(), three.data.size());
        EXPECT_EQ(0, std::memcmp(one.data.data(), three.data.data(), one.data.size() * 4));
        // A frame radius of its own: PCL's behaviour too.
        const Features pcl = run_descriptor(std::string(m) + "_pcl", c, kp, p, 1);
        expect_close(compare(one, pcl), (std::string(m) + " lrf 0.05 vs PCL").c_str(), 55);
    }
}

TEST(ShotKernel, SmallNeighbourhoodsAreUndefinedAsInPcl) {
    // Four points within r of the first: fewer than 5 -> NaN; a fifth point -> a frame and a row.
    Cloud c;
    c.points = {{0, 0, 0}, {0.1f, 0, 0}, {0, 0.1f, 0.01f}, {-0.1f, 0.02f, 0}, {0, -0.1f, 0.03f}};
    c.normals.assign(c.points.size(), Vec3f(0, 0, 1));
    Keypoints kp;
    kp.points = {c.points[0]};
    kp.source_index = {0};
    kp.response = {1.0f};
    const json p = {{"radius_m", 0.5}};
    for (const char* m : {"shot", "shot_pcl"})
        EXPECT_TRUE(std::isnan(run_descriptor(m, c, kp, p).data[0])) << m;
    c.points.push_back({0.05f, 0.07f, -0.02f});
    c.normals.push_back({0, 0, 1});
    const Features a = run_descriptor("shot", c, kp, p), b = run_descriptor("shot_pcl", c, kp, p);
    ASSERT_FALSE(std::isnan(a.data[0]));
    expect_close(compare(a, b), "six points", 1);
    // A frame from a larger radius (all eight points) but a histogram radius holding three (the
    // query and two at a non-zero distance, which would vote): the histogram's own "fewer than
    // 5" rule gives NaN, in PCL too.
    c.points.push_back({0.02f, 0, 0});
    c.points.push_back({0, 0.02f, 0.001f});
    c.normals.resize(c.points.size(), Vec3f(0, 0, 1));
    const json small = {{"radius_m", 0.06}, {"lrf_radius_m", 0.5}};
    for (const char* m : {"shot", "shot_pcl"})
        EXPECT_TRUE(std::isnan(run_descriptor(m, c, kp, small).data[0])) << m;
    // A keypoint far off the surface (z 1e30: the grid's cell range is clamped before its cast)
    // has no neighbours: NaN.
    Keypoints far;
    far.points = {{0.05f, 0.05f, 1e30f}};
    far.source_index = {-1};
    far.response = {1.0f};
    EXPECT_TRUE(std::isnan(run_descriptor("shot", c, far, p).data[0]));
}

// The per-view surface memo: a cloud of the same size with other colours or other normals is
// another surface (its rows agree with PCL's on the changed cloud, not with the memoised one).
TEST(ShotKernel, MemoSeesChangedColoursAndNormals) {
    const Cloud c = with_normals(test::room_view_crop(0.2), 0.05);
    const Keypoints kp = every(c, c.size() / 60);
    const json p = {{"radius_m", 0.08}};
    const Features first = run_descriptor("shot_color", c, kp, p);
    Cloud recoloured = c;
    for (size_t i = 0; i < c.size(); ++i) recoloured.colors[i] = c.colors[(i * 7 + 3) % c.size()];
    const Features a = run_descriptor("shot_color", recoloured, kp, p);
    EXPECT_NE(a.data, first.data);
    expect_close(compare(a, run_descriptor("shot_color_pcl", recoloured, kp, p)),
                 "recoloured crop vs PCL", 55);
    Cloud turned = c;
    for (size_t i = 0; i < c.size(); i += 2) turned.normals[i] = -c.normals[i];
    const Features b = run_descriptor("shot", turned, kp, p);
    EXPECT_NE(b.data, run_descriptor("shot", c, kp, p).data);
    expect_close(compare(b, run_descriptor("shot_pcl", turned, kp, p)),
                 "half the normals flipped vs PCL", 55);
}

// Pure white: PCL's RGB2CIELAB indexes its f table at int(1.0f * 4000) = 4000, one past its
// end (undefined behaviour; in Debian's libpcl_features it reads the next table's 0.0 and gives
// Lab (-16, 120, -120)); ours takes the last entry, the CIELab of white. The one colour of 2^24
// where the two differ (shot_kernel.cpp rgb_to_lab).
TEST(ShotKernel, CieLabOfKnownColours) {
    float L, A, B;
    shot::rgb_to_lab(255, 255, 255, L, A, B);
    EXPECT_NEAR(L, 100.0f, 0.05f);
    EXPECT_NEAR(A, 0.0f, 0.2f);
    EXPECT_NEAR(B, 0.0f, 0.2f);
    shot::rgb_to_lab(0, 0, 0, L, A, B);
    EXPECT_NEAR(L, 0.0f, 1e-4f);
    // sRGB red is L 53.24, a 80.09, b 67.20 (D65); PCL's tables quantise f(t) to 1/4000.
    shot::rgb_to_lab(255, 0, 0, L, A, B);
    EXPECT_NEAR(L, 53.24f, 0.3f);
    EXPECT_NEAR(A, 80.09f, 0.6f);
    EXPECT_NEAR(B, 67.20f, 0.6f);
}

}  // namespace
}  // namespace pcb
