// Kinect realism: the same statistics (tests/kinect_stats.hpp) on the real Kinect frames of
// tests/data/real, on room_scan's default camera and on its calibrated camera.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <memory>

#include "core/registry.hpp"
#include "datasets/room_scan.hpp"
#include "kinect_stats.hpp"
#include "test_util.hpp"

namespace pcb {
namespace {

using namespace kinect;

// A wall at z_far and a box whose front face is at z_near, 0.4 m wide and 0.3 m tall about the
// optical axis, 2 cm deep, in the camera frame (the camera at the origin looking along +z).
struct EdgeScene {
    Scene scene;
    std::unique_ptr<RayCaster> caster;
    EdgeScene(double z_near, double z_far, Rgb8 wall = {200, 200, 200}) {
        Material m;
        m.colour = wall;
        Material box;
        box.colour = {180, 180, 180};
        Pose T = Pose::Identity();
        T.translation() = Vec3d(0, 0, z_far + 0.05);
        scene.add_box(T, Vec3f(8, 8, 0.1f), scene.add_material(m));
        T.translation() = Vec3d(0, 0, z_near + 0.01);
        scene.add_box(T, Vec3f(0.4f, 0.3f, 0.02f), scene.add_material(box));
        caster = std::make_unique<RayCaster>(scene.mesh);
    }
};

DepthCameraModel exact_camera(double baseline_m) {
    DepthCameraModel m;
    m.noise = false;
    m.projector_baseline_m = baseline_m;
    return m;
}

// Independent of the ray cast: the wall point of pixel u on row v (through a = (u - cx)/f) is
// lit unless the segment from the projector (b, 0, 0) to it, (b + (a·z_far − b)·z/z_far) at depth
// z, crosses the box's front face (|x| ≤ 0.2, |y| ≤ 0.15 at z_near); the camera sees the wall
// there only outside the box (|a·z_near| > 0.2 or |y| > 0.15). The box's front edge is the one
// that casts the shadow (its 2 cm depth lies inside the cone), so this is exact.
TEST(KinectRealism, ProjectorShadowMatchesTheAnalyticGeometryPixelByPixel) {
    for (double b : {0.075, -0.075, 0.15}) {
        for (auto [zn, zf] : {std::pair{1.0, 2.0}, std::pair{0.8, 3.0}}) {
            SCOPED_TRACE(testing::Message() << "b " << b << " near " << zn << " far " << zf);
            const EdgeScene s(zn, zf);
            const DepthCameraModel m = exact_camera(b);
            const Scan scan = scan_depth_camera(s.scene, *s.caster, m, Pose::Identity(), 1, 2);
            const DepthImage img = image_of_scan(scan.cloud, m.camera);
            const PinholeCamera& c = m.camera;
            size_t wrong = 0, shadowed = 0;
            for (int v = 0; v < c.height; ++v)
                for (int u = 0; u < c.width; ++u) {
                    const double a = (u - c.cx) / c.fx, e = (v - c.cy) / c.fy;
                    const bool on_box = std::abs(a * zn) <= 0.2 && std::abs(e * zn) <= 0.15;
                    const double x = b + (a * zf - b) * zn / zf, y = e * zn;  // at z_near
                    const bool lit = on_box || !(std::abs(x) <= 0.2 && std::abs(y) <= 0.15);
                    // Pixels within 1e-3 px of a boundary could go either way in float.
                    const double margin = 1e-3 / c.fx;
                    const bool near_boundary = std::abs(std::abs(x) - 0.2) < margin ||
                                               std::abs(std::abs(a * zn) - 0.2) < margin;
                    if (!near_boundary) wrong += lit != img.valid(u, v);
                    shadowed += !lit;
                }
            EXPECT_EQ(wrong, 0u);
            // The band is f·|b|·(1/z_near − 1/z_far) wide, on the side away from the projector.
            const double width = c.fx * std::abs(b) * (1 / zn - 1 / zf);
            const auto ev = shadow_events(img);
            ASSERT_FALSE(ev.empty());
            for (const auto& sh : ev) {
                EXPECT_NEAR(sh.width, width, 1.0);
                EXPECT_NEAR(sh.predicted(c.fx, std::abs(b)), width, 0.02 * width);
                EXPECT_EQ(sh.near_on_right, b > 0);  // the shadow lies left of the box for b > 0
            }
            EXPECT_NEAR(double(shadowed) / ev.size(), width, 1.0);  // ev: one per shadowed row
        }
    }
    // Without a projector offset every pixel returns (the model of before).
    const EdgeScene s(1.0, 2.0);
    const DepthCameraModel m = exact_camera(0.0);
    EXPECT_EQ(scan_depth_camera(s.scene, *s.caster, m, Pose::Identity(), 1, 2).cloud.size(),
              size_t(m.camera.width) * m.camera.height);
}

TEST(KinectRealism, DarkSurfacesDropOutAsTheRampSays) {
    // Brightness 0 with dark_dropout 0.9: 90 % lost; brightness 0.125 of threshold 0.25: 45 %;
    // brightness 0.5: none. Binomial sd over ~300k pixels is below 0.001.
    for (auto [grey, expected] :
         {std::pair{0, 0.9}, std::pair{32, 0.9 * (1 - 32 / 255.0 / 0.25)}, std::pair{128, 0.0}}) {
        const EdgeScene s(1.0, 2.0, Rgb8{uint8_t(grey), uint8_t(grey), uint8_t(grey)});
        DepthCameraModel m = exact_camera(0.0);
        m.dark_dropout = 0.9;
        const Scan scan = scan_depth_camera(s.scene, *s.caster, m, Pose::Identity(), 3, 2);
        const DepthImage img = image_of_scan(scan.cloud, m.camera);
        size_t wall = 0, lost = 0;
        for (int v = 0; v < img.H; ++v)
            for (int u = 0; u < img.W; ++u) {
                const double a = (u - m.camera.cx) / m.camera.fx;
                const double e = (v - m.camera.cy) / m.camera.fy;
                if (std::abs(a) <= 0.25 && std::abs(e) <= 0.2) continue;  // the box and its rim
                ++wall;
                lost += !img.valid(u, v);
            }
        EXPECT_NEAR(double(lost) / wall, expected, 0.005) << "grey " << grey;
    }
}

TEST(KinectRealism, GrazingDropoutRampsToTheIncidenceLimit) {
    // A plane tilted by 70 deg about the camera's y axis: incidence 70 deg at the centre column,
    // varying along the row; dropout rises from 0 at 60 deg to 1 at 80 deg.
    Scene scene;
    Material mat;
    Pose T = Pose::Identity();
    T.linear() = Eigen::AngleAxisd(70 * M_PI / 180, Vec3d::UnitY()).toRotationMatrix();
    T.translation() = Vec3d(0, 0, 2.0);
    scene.add_box(T, Vec3f(20, 20, 0.001f), scene.add_material(mat));
    const RayCaster caster(scene.mesh);
    DepthCameraModel m = exact_camera(0.0);
    m.grazing_dropout_deg = 60;
    const Scan all = scan_depth_camera(scene, caster, exact_camera(0.0), Pose::Identity(), 1, 2);
    const Scan some = scan_depth_camera(scene, caster, m, Pose::Identity(), 1, 2);
    // Expected survivors from the truth's normals: 1 − (θ − 60)/(80 − 60) per return.
    double expected = 0;
    for (size_t i = 0; i < all.truth.size(); ++i) {
        const Vec3f ray = all.truth.points[i].normalized();
        const double deg = std::acos(std::abs(ray.dot(all.truth.normals[i]))) * 180 / M_PI;
        expected += std::clamp(1 - (deg - 60) / 20, 0.0, 1.0);
    }
    ASSERT_GT(all.cloud.size(), 100000u);
    EXPECT_NEAR(double(some.cloud.size()), expected, 0.01 * all.cloud.size());
    EXPECT_LT(double(some.cloud.size()), 0.8 * all.cloud.size());
}

const DatasetInfo& room() { return *Registry::get().dataset("room_scan"); }

// A full-resolution room_scan view as a depth image, with the colours of every pixel (from a
// noise-free scan that returns everywhere).
DepthImage room_view(const json& given, const std::string& view, std::vector<Rgb8>* colours) {
    const Params p = resolve_params(room().params, given, "test");
    const DatasetItem item = room().make(p, view, 7);
    const PinholeCamera cam = room_camera(p).camera;
    if (colours) {
        json all = given;
        all["noise"] = false;
        all["max_incidence_deg"] = 90.0;
        all["projector_baseline_m"] = 0.0;
        all["dark_dropout"] = 0.0;
        all["invalid_left_px"] = 0;
        all["invalid_right_px"] = 0;
        const Params pa = resolve_params(room().params, all, "test");
        *colours = image_of_scan(room().make(pa, view, 7).input, cam).rgb;
    }
    return image_of_scan(item.input, cam);
}

// The calibrated Kinect of docs/datasets.md ("Kinect realism"): the room_scan params that differ
// from the defaults.
const json kCalibrated = {{"sigma_z_coeff", 0.65e-3},    {"projector_baseline_m", -0.075},
                          {"dark_dropout", 0.05},        {"dark_threshold", 0.125},
                          {"depth_resolution_m", 0.001}, {"invalid_left_px", 8},
                          {"invalid_right_px", 31}};

// Right-edge columns that never return (at least 99 % invalid), counted from the edge.
int invalid_right_columns(const DepthImage& img) {
    int n = 0;
    for (int u = img.W - 1; u >= 0; --u, ++n) {
        int bad = 0;
        for (int v = 0; v < img.H; ++v) bad += !img.valid(u, v);
        if (bad < 0.99 * img.H) break;
    }
    return n;
}

struct Row {
    std::string name;
    double valid = 0, step09 = 0, step20 = 0, k = 0;
    size_t sh_left = 0, sh_right = 0;
    double ratio_left = 0, ratio_right = 0, dark0 = 0, dark1 = 0;
    int right_cols = 0;
};

Row stats_of(const std::string& name, const DepthImage& img, const std::vector<Rgb8>& colours,
             double baseline_m) {
    Row r;
    r.name = name;
    r.valid = valid_fraction(img);
    r.step09 = quantisation_step(img, 0.9);
    r.step20 = quantisation_step(img, 2.0);
    r.k = noise_coeff(planar_noise(img));
    const auto ev = shadow_events(img);
    r.ratio_left = shadow_ratio(img, ev, false, baseline_m, r.sh_left);
    r.ratio_right = shadow_ratio(img, ev, true, baseline_m, r.sh_right);
    const auto dark = invalid_by_brightness(img, colours, 8);
    r.dark0 = dark[0], r.dark1 = dark[1];
    r.right_cols = invalid_right_columns(img);
    return r;
}

void print(const Row& r) {
    std::printf(
        "%-22s valid %5.1f %%  step@0.9 %5.2f mm  step@2.0 %5.2f mm  k %.2e/m  "
        "shadow near-left %3zu x%.2f near-right %3zu x%.2f  dark %.3f %.3f  right "
        "cols %d\n",
        r.name.c_str(), 100 * r.valid, 1000 * r.step09, 1000 * r.step20, r.k, r.sh_left,
        r.ratio_left, r.sh_right, r.ratio_right, r.dark0, r.dark1, r.right_cols);
}

// Real frames against room_scan's default and calibrated cameras, every number from the same
// functions. The quantisation at 0.9 m needs depths there, which the room's views lack: it is
// measured on a box at 0.9 m before a wall at 2 m, seen by the same camera.
TEST(KinectRealism, CalibratedCameraMatchesTheRealFramesSideBySide) {
    std::vector<Row> real;
    for (const char* f :
         {"kinect_frame0.pcd", "kinect_frame1.pcd", "kinect_frame2.pcd", "office1.pcd"}) {
        const DepthImage img = read_organised_pcd(test::test_data(std::string("real/") + f));
        EXPECT_NEAR(img.fx, 525.0, 1.0);  // OpenNI's registered depth: the RGB camera's focal
        real.push_back(stats_of(f, img, img.rgb, 0.075));
        print(real.back());
    }
    auto ours = [&](const std::string& name, const json& given) {
        std::vector<Row> rows;
        for (const char* view : {"view_000", "view_030", "view_060"}) {
            std::vector<Rgb8> colours;
            const DepthImage img = room_view(given, view, &colours);
            rows.push_back(stats_of(name + " " + view, img, colours, 0.075));
            print(rows.back());
        }
        // The step at 0.9 m from a plane at 0.9 m turned 45 deg (depths 0.6-1.5 m).
        Scene plane;
        Pose T = Pose::Identity();
        T.linear() = Eigen::AngleAxisd(M_PI / 4, Vec3d::UnitY()).toRotationMatrix();
        T.translation() = Vec3d(0, 0, 0.9);
        plane.add_box(T, Vec3f(3, 3, 0.001f), plane.add_material(Material{}));
        const struct {
            Scene& scene;
            std::unique_ptr<RayCaster> caster;
        } box{plane, std::make_unique<RayCaster>(plane.mesh)};
        const DepthCameraModel m = room_camera(resolve_params(room().params, given, "test"));
        const DepthImage img = image_of_scan(
            scan_depth_camera(box.scene, *box.caster, m, Pose::Identity(), 5, 2).cloud, m.camera);
        const double step09 = quantisation_step(img, 0.9);
        std::printf("%-22s step@0.9 %5.2f mm (tilted plane)\n", name.c_str(), 1000 * step09);
        for (auto& r : rows) r.step09 = step09;
        return rows;
    };
    const auto def = ours("default", json::object());
    const auto cal = ours("calibrated", kCalibrated);
    auto mean = [](const std::vector<Row>& rows, double Row::*f, size_t n) {
        double s = 0;
        for (size_t i = 0; i < n; ++i) s += rows[i].*f;
        return s / n;
    };
    // Valid share: the real frames 88.3-88.4 %, office1 82.8 %; ours by default 99 %.
    const double real_valid = mean(real, &Row::valid, 3);
    EXPECT_GT(mean(def, &Row::valid, 3), 0.98);
    EXPECT_NEAR(mean(cal, &Row::valid, 3), real_valid, 0.07);
    // Quantisation: z² · d_step / (f·b) on both; within 5 % at 0.9 m (frame 0) and 2 m (office1).
    EXPECT_NEAR(cal[0].step09, real[0].step09, 0.05 * real[0].step09);
    EXPECT_NEAR(mean(cal, &Row::step20, 3), real[3].step20, 0.05 * real[3].step20);
    // Plane-fit noise: k of sigma = k z² within 20 % of the Kinect frames' (0.7-1.6 m); the
    // default is 1.6× that. (office1, 1.9-5 m, has k = 0.58e-3: real noise grows slower than z².)
    const double real_k = mean(real, &Row::k, 3);
    EXPECT_NEAR(mean(cal, &Row::k, 3), real_k, 0.2 * real_k);
    EXPECT_GT(mean(def, &Row::k, 3), 1.5 * real_k);
    // Shadow side: in every real frame more bands lie beside a near surface on their left than
    // on their right; so in ours with the projector at -x, and with more events than by default.
    for (const auto& r : real) EXPECT_GT(r.sh_left, r.sh_right) << r.name;
    // The projector adds bands on that side only (the default's bands are other gaps).
    long gain_left = 0, gain_right = 0;
    for (size_t i = 0; i < 3; ++i) {
        gain_left += long(cal[i].sh_left) - long(def[i].sh_left);
        gain_right += long(cal[i].sh_right) - long(def[i].sh_right);
    }
    EXPECT_GT(gain_left, 300);
    EXPECT_LT(gain_right, gain_left / 10);
    // Right border: the real frames never return in their last 31 columns (office1: 28).
    for (size_t i = 0; i < 3; ++i) EXPECT_EQ(real[i].right_cols, 31) << real[i].name;
    for (const auto& r : cal) EXPECT_EQ(r.right_cols, 31);
    // Dark surfaces (brightness 0-31 and 32-63), away from the image border: the frames lose
    // 2.3 % and 0.1 %; our ramp gives 0.05·(1 − b/0.125) at the bins' centres, on a wall of each
    // grey.
    for (auto [grey, bin] : {std::pair{16, 0}, std::pair{48, 1}}) {
        const EdgeScene s(1.0, 2.0, Rgb8{uint8_t(grey), uint8_t(grey), uint8_t(grey)});
        const DepthCameraModel m = room_camera(resolve_params(room().params, kCalibrated, "test"));
        const Scan scan = scan_depth_camera(s.scene, *s.caster, m, Pose::Identity(), 9, 2);
        DepthImage img = image_of_scan(scan.cloud, m.camera);
        std::vector<Rgb8> colours(img.xyz.size(),
                                  Rgb8{uint8_t(grey), uint8_t(grey), uint8_t(grey)});
        const double ours_dark = invalid_by_brightness(img, colours, 8)[bin];
        const double real_dark = bin == 0 ? mean(real, &Row::dark0, 3) : mean(real, &Row::dark1, 3);
        std::printf("dark bin %d: real %.3f calibrated %.3f\n", bin, real_dark, ours_dark);
        EXPECT_NEAR(ours_dark, real_dark, 0.025);
    }
}

}  // namespace
}  // namespace pcb
