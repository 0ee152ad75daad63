// Real captures (tests/data/real, PCL's own test data; provenance in its README): organised
// Kinect frames with NaN pixels read with the drop policy, their finite counts checked against
// a count made here without our reader (the PCD's LZF-compressed columns decoded by hand), our
// filters equal to their PCL peers on them, GNG on them, and two Stanford bunny scans registered
// by detector + descriptor + ransac + icp to the ground-truth pose.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "core/error.hpp"
#include "core/io.hpp"
#include "core/registry.hpp"
#include "harness/execute.hpp"
#include "harness/manifest.hpp"
#include "io_test_util.hpp"
#include "kinect_stats.hpp"
#include "test_util.hpp"

namespace pcb {
namespace {

std::string bytes_of(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
}

// Points of a binary_compressed PCD whose x, y and z are all finite, counted from the file's
// bytes: the header, then uint32 compressed and uncompressed sizes, then the LZF data, which
// holds the fields column after column (x of every point, then y, ...). Needs x y z as the first
// three 4-byte float fields.
size_t finite_points_by_hand(const std::string& path, size_t& total) {
    const std::string file = bytes_of(path);
    const std::string marker = "DATA binary_compressed\n";
    const size_t data = file.find(marker);
    EXPECT_NE(data, std::string::npos) << path;
    std::istringstream header(file.substr(0, data));
    for (std::string line; std::getline(header, line);) {
        if (line.rfind("FIELDS", 0) == 0) {
            EXPECT_EQ(line.substr(0, 14), "FIELDS x y z r") << path;
        }
        if (line.rfind("SIZE", 0) == 0) {
            EXPECT_EQ(line, "SIZE 4 4 4 4") << path;
        }
        if (line.rfind("POINTS", 0) == 0) total = std::stoul(line.substr(7));
    }
    const auto* p = reinterpret_cast<const uint8_t*>(file.data()) + data + marker.size();
    uint32_t compressed = 0, raw = 0;
    std::memcpy(&compressed, p, 4);
    std::memcpy(&raw, p + 4, 4);
    const std::vector<uint8_t> cols = kinect::lzf_decompress(p + 8, compressed, raw);
    EXPECT_EQ(cols.size(), raw);
    size_t finite = 0;
    for (size_t i = 0; i < total; ++i) {
        bool ok = true;
        for (size_t axis = 0; axis < 3; ++axis) {
            float v;
            std::memcpy(&v, cols.data() + 4 * (axis * total + i), 4);
            ok = ok && std::isfinite(v);
        }
        finite += ok;
    }
    return finite;
}

Cloud read_dropping(const std::string& name, ReadReport* report = nullptr) {
    ReadOptions o;
    o.non_finite = NonFinitePolicy::drop;
    o.report = report;
    return read_cloud(test::test_data("real/" + name), o);
}

Cloud apply(const std::string& method, const json& given, const Cloud& in, int threads = 2) {
    const MethodInfo* m = Registry::get().method(method);
    Context ctx{7, threads};
    return m->make_cloud_stage(resolve_params(m->params, given, method))->apply(in, ctx);
}

TEST(RealCaptures, KinectFramesReadWithTheDropPolicy) {
    for (const char* name :
         {"kinect_frame0.pcd", "kinect_frame1.pcd", "kinect_frame2.pcd", "office1.pcd"}) {
        SCOPED_TRACE(name);
        size_t total = 0;
        const size_t expected = finite_points_by_hand(test::test_data("real/") + name, total);
        ReadReport report;
        const Cloud c = read_dropping(name, &report);
        EXPECT_EQ(total, 640u * 480u);
        EXPECT_EQ(c.size(), expected);
        EXPECT_EQ(report.points_read, total);
        EXPECT_EQ(report.dropped_nonfinite, total - expected);
        EXPECT_TRUE(c.has_colors());
        for (const auto& q : c.points) ASSERT_TRUE(q.allFinite());
    }
    // The README's shares of valid pixels: 88.4 % (frame 0) and 82.8 % (office1).
    EXPECT_NEAR(read_dropping("kinect_frame0.pcd").size() / 307200.0, 0.884, 0.0005);
    EXPECT_NEAR(read_dropping("office1.pcd").size() / 307200.0, 0.828, 0.0005);
    // The reject policy (the default) names the file and says how to drop.
    EXPECT_TRUE(iotest::throws_with(
        [] { read_cloud(test::test_data("real/kinect_frame0.pcd")); },
        {"kinect_frame0.pcd", "non-finite", "--non-finite drop", "\"non_finite\": \"drop\""}));
}

// Same points, same order, coordinates equal to float rounding (both take centroids).
void expect_same_cloud(const Cloud& a, const Cloud& b, float tol) {
    ASSERT_EQ(a.size(), b.size());
    float worst = 0.f;
    for (size_t i = 0; i < a.size(); ++i)
        worst = std::max(worst, (a.points[i] - b.points[i]).cwiseAbs().maxCoeff());
    EXPECT_LE(worst, tol);
}

TEST(RealCaptures, KinectFrameFiltersEqualTheirPclPeersAndGngRuns) {
    const Cloud frame = read_dropping("kinect_frame0.pcd");
    const Cloud ours = apply("voxel_grid", {{"leaf_m", 0.01}}, frame);
    const Cloud pcl = apply("voxel_grid_pcl", {{"leaf_m", 0.01}}, frame);
    EXPECT_GT(ours.size(), 5000u);
    expect_same_cloud(ours, pcl, 1e-6f);
    const Cloud sor = apply("sor", {{"k", 20}, {"std_mul", 1.0}}, frame);
    const Cloud sor_pcl = apply("sor_pcl", {{"k", 20}, {"std_mul", 1.0}}, frame, 1);
    EXPECT_LT(sor.size(), frame.size());
    EXPECT_EQ(sor.points, sor_pcl.points);  // the same inlier set, in input order
    const Cloud gng = apply("gng", {{"neurons", 2000}, {"lambda", 100}}, frame);
    EXPECT_EQ(gng.size(), 2000u);
    for (const auto& q : gng.points) ASSERT_TRUE(q.allFinite());
}

// bun4 into bun0's frame: normals re-estimated on both scans, every point a keypoint (a voxel
// far below the 6 mm spacing), FPFH, our RANSAC, then ICP. The identity is 34 deg off.
TEST(RealCaptures, BunnyScansRegisterToTheGroundTruthPose) {
    // A fixed folder: the dataset's root enters the run id and so RANSAC's seed, and a folder
    // per process made the numbers change from run to run (RRE 2.06 deg once in a fresh clone).
    namespace fs = std::filesystem;
    struct FixedDir {
        std::string path = (fs::temp_directory_path() / "pcbench_test_bunny_scans").string();
        std::string file(const std::string& name) const { return path + "/" + name; }
    } dir;
    fs::create_directories(dir.path);
    for (const char* f : {"bun0.pcd", "bun4.pcd"})
        fs::copy_file(test::test_data(std::string("real/") + f), dir.file(f),
                      fs::copy_options::overwrite_existing);
    std::istringstream gt(bytes_of(test::test_data("real/bunny_T_bun0_bun4.txt")));
    std::string row, rows;
    for (double v; gt >> v;) rows += " " + json(v).dump();
    {
        std::ofstream poses(dir.file("poses.txt"));
        poses << "bun0.pcd 1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\nbun4.pcd" << rows << "\n";
    }
    const ojson manifest = {
        {"name", "bunny"},
        {"dataset",
         {{"generator", "cloud_folder"},
          {"params", {{"root", dir.path}, {"pattern", "*.pcd"}, {"poses", "poses.txt"}}},
          {"pairs", {{"gap", 1}}}}},
        {"stages",
         {{"normals", {{{"method", "normals_pcl"}, {"params", {{"radius_m", 0.015}}}}}},
          {"detector", {{{"method", "uniform"}, {"params", {{"leaf_m", 0.001}}}}}},
          {"descriptor",
           {{{"method", "fpfh"}, {"params", {{"radius_m", 0.03}, {"normal_radius_m", 0.015}}}}}},
          {"coarse",
           {{{"method", "ransac"},
             {"params",
              {{"inlier_threshold_m", 0.01}, {"max_iterations", 100000}, {"confidence", 0.999}}}}}},
          {"refine",
           {{{"method", "icp"}, {"params", {{"max_correspondence_distance_m", 0.01}}}}}}}},
        {"metrics", {"transform_error"}}};
    const Plan plan = make_plan(manifest, "bunny.json");
    ASSERT_EQ(plan.runs.size(), 1u);
    const RunRecord record = execute_run(plan, plan.runs[0], 2);
    ASSERT_EQ(record.status, "ok") << record.error.value_or("");
    EXPECT_LE(record.metrics.at("rte_m"), 0.005);
    EXPECT_LE(record.metrics.at("rre_deg"), 2.0);
    EXPECT_EQ(record.counts.at("keypoints.detector"), 397);  // every point of bun0
    // The identity fails the bound: the scans are 34 deg apart.
    const Eigen::Matrix3d R = [&] {
        std::istringstream in(rows);
        Eigen::Matrix4d T;
        for (int i = 0; i < 16; ++i) in >> T(i / 4, i % 4);
        return Eigen::Matrix3d(T.block<3, 3>(0, 0));
    }();
    EXPECT_GT(Eigen::AngleAxisd(R).angle() * 180.0 / M_PI, 30.0);
}

}  // namespace
}  // namespace pcb
