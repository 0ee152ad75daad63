// Loaders of public dataset layouts (datasets/loader_*.cpp): each test writes a small fixture in
// the real layout, reads it back through the registry, and checks the clouds, poses and pair
// transforms against values computed here independently; malformed files must give errors that
// name the file and the line.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/error.hpp"
#include "core/io.hpp"
#include "core/mesh_bvh.hpp"
#include "core/random.hpp"
#include "core/registry.hpp"
#include "datasets/loaders.hpp"
#include "io_test_util.hpp"

namespace pcb {
namespace {

namespace fs = std::filesystem;
using iotest::throws_with;

class Loaders : public test::TempDirTest {
protected:
    // Writes text to path(rel), creating the folders on the way; returns the full path.
    std::string put(const std::string& rel, const std::string& text) const {
        const std::string p = path(rel);
        fs::create_directories(fs::path(p).parent_path());
        test::write_text(p, text);
        return p;
    }
    std::string mkdir(const std::string& rel) const {
        fs::create_directories(path(rel));
        return path(rel);
    }
};

const DatasetInfo& dataset(const std::string& name) {
    const DatasetInfo* d = Registry::get().dataset(name);
    if (!d) throw std::runtime_error("dataset " + name + " is not registered");
    return *d;
}

Params params(const std::string& name, const json& given) {
    return resolve_params(dataset(name).params, given, name);
}

std::string fmt(double v) {
    std::ostringstream s;
    s.precision(17);
    s << v;
    return s.str();
}

// "r00 r01 r02 t0 r10 ... t2": the 3x4 of a pose, row by row.
std::string row_3x4(const Pose& T) {
    std::string out;
    for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 4; ++c) out += (out.empty() ? "" : " ") + fmt(T.matrix()(r, c));
    return out;
}

std::string rows_4x4(const Eigen::Matrix4d& m, const char* sep = "\n") {
    std::string out;
    for (int r = 0; r < 4; ++r) {
        for (int c = 0; c < 4; ++c) out += (c ? " " : "") + fmt(m(r, c));
        out += sep;
    }
    return out;
}

Pose make_pose(const Eigen::Matrix3d& R, const Vec3d& t) {
    Pose T = Pose::Identity();
    T.linear() = R;
    T.translation() = t;
    return T;
}

Pose random_pose(std::mt19937_64& rng, double max_t) {
    const Vec3d axis(normal01(rng), normal01(rng), normal01(rng));
    const double angle = uniform01(rng) * 3.0;
    const Vec3d t(uniform01(rng) * max_t, uniform01(rng) * max_t, uniform01(rng) * max_t);
    return make_pose(Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix(), t);
}

Cloud cloud_of(const std::vector<Vec3d>& points) {
    Cloud c;
    for (const auto& p : points) c.points.push_back(p.cast<float>());
    return c;
}

// Loaders ignore the run seed: two seeds give the same clouds.
bool seed_is_ignored(const DatasetInfo& d, const Params& p, const std::string& id) {
    const DatasetItem a = d.make(p, id, 1), b = d.make(p, id, 2);
    return a.input.points == b.input.points && a.gt.points == b.gt.points &&
           (a.input_b == nullptr) == (b.input_b == nullptr) &&
           (!a.input_b || a.input_b->points == b.input_b->points);
}

double max_gap(const std::vector<Vec3f>& a, const std::vector<Vec3d>& b) {
    double worst = 0.0;
    for (size_t i = 0; i < a.size(); ++i)
        worst = std::max(worst, (a[i].cast<double>() - b[i]).norm());
    return worst;
}

// ---------------------------------------------------------------- KITTI odometry

// Tr = T_cam0_velo of the KITTI convention (velodyne x forward, y left, z up; camera x right,
// y down, z forward) plus a lever arm.
const Eigen::Matrix3d kTrR = (Eigen::Matrix3d() << 0, -1, 0, 0, 0, -1, 1, 0, 0).finished();
const Vec3d kTrT(0.1, -0.2, 0.3);

struct KittiFixture {
    std::string root;
    std::vector<Pose> P;                   // camera-0 poses written to poses/00.txt
    std::vector<std::vector<Vec3d>> scan;  // points of each scan in its velodyne frame
    Vec3d world = Vec3d(4.0, -1.5, 0.7);   // seen by every scan (point 0)
};

KittiFixture write_kitti(const std::string& base, bool with_poses = true) {
    KittiFixture f;
    f.root = base + "/kitti/dataset";
    // P_0 = I; P_1 = a 90° turn about the camera's -y axis (up) after 2 m forward; P_2 another.
    const Eigen::Matrix3d yaw90 = (Eigen::Matrix3d() << 0, 0, -1, 0, 1, 0, 1, 0, 0).finished();
    f.P = {Pose::Identity(), make_pose(yaw90, Vec3d(0, 0, 2)),
           make_pose(Eigen::AngleAxisd(0.3, Vec3d(0.2, -1, 0.1).normalized()).toRotationMatrix(),
                     Vec3d(0.5, 0.1, 3.5))};
    const Pose tr = make_pose(kTrR, kTrT);
    std::string poses;
    for (size_t k = 0; k < f.P.size(); ++k) {
        poses += row_3x4(f.P[k]) + "\n";
        // Where the world point (velodyne frame of scan 0) appears in scan k: velo_0 -> cam_0
        // (Tr), cam_0 -> cam_k (P_k^-1), cam_k -> velo_k (Tr^-1).
        const Vec3d in_k = tr.inverse() * (f.P[k].inverse() * (tr * f.world));
        f.scan.push_back({in_k, Vec3d(1.0 + k, 2.0, -0.5), Vec3d(-3.0, 0.25 * k, 1.0)});
        char name[32];
        std::snprintf(name, sizeof name, "%06zu.bin", k);
        Cloud c = cloud_of(f.scan.back());
        c.intensity = {0.1f * static_cast<float>(k), 0.5f, 0.9f};
        fs::create_directories(f.root + "/sequences/00/velodyne");
        write_kitti_bin(f.root + "/sequences/00/velodyne/" + name, c);
    }
    test::write_text(
        f.root + "/sequences/00/calib.txt",
        "P0: 7.188560e+02 0 6.071928e+02 0 0 7.188560e+02 1.852157e+02 0 0 0 1 0\n"
        "P1: 7.188560e+02 0 6.071928e+02 -3.861448e+02 0 7.188560e+02 1.852157e+02 0 0 0 1 0\n"
        "Tr: " +
            row_3x4(tr) + "\n");
    if (with_poses) {
        fs::create_directories(f.root + "/poses");
        test::write_text(f.root + "/poses/00.txt", poses);
    }
    return f;
}

TEST_F(Loaders, KittiPosesComposeTrInverseP_Tr) {
    const KittiFixture f = write_kitti(dir_.string());
    const DatasetInfo& d = dataset("kitti_odometry");
    EXPECT_TRUE(d.is_loader());
    const Params p = params("kitti_odometry", {{"root", f.root}});
    ASSERT_EQ(d.items(p), (std::vector<std::string>{"000000", "000001", "000002"}));
    const auto poses = d.poses(p);
    ASSERT_EQ(poses.size(), 3u);
    EXPECT_TRUE(poses[0].matrix().isApprox(Eigen::Matrix4d::Identity(), 1e-12));
    // By hand: Tr^-1 P_1 Tr = [R^T Rp R | R^T (Rp t + tp - t)] with R = kTrR, t = kTrT,
    // Rp = the turn about the camera's -y (the velodyne's z): a +90° yaw, translation
    // R^T ((-0.3, -0.2, 0.1) + (0, 0, 2) - (0.1, -0.2, 0.3)) = R^T (-0.4, 0, 1.8) = (1.8, 0.4, 0).
    Eigen::Matrix4d expected;
    expected << 0, -1, 0, 1.8, 1, 0, 0, 0.4, 0, 0, 1, 0, 0, 0, 0, 1;
    EXPECT_LT((poses[1].matrix() - expected).cwiseAbs().maxCoeff(), 1e-12) << poses[1].matrix();
    // The world point seen in every scan maps to the same world point through each pose.
    for (size_t k = 0; k < 3; ++k) {
        SCOPED_TRACE(k);
        const DatasetItem item = d.make(p, d.items(p)[k], 99);
        ASSERT_TRUE(item.pose.has_value());
        EXPECT_EQ(item.pose->matrix(), poses[k].matrix());
        ASSERT_EQ(item.input.size(), 3u);
        EXPECT_LT((*item.pose * item.input.points[0].cast<double>() - f.world).norm(), 1e-5);
        ASSERT_TRUE(item.input.has_intensity());  // reflectance -> intensity
        EXPECT_FLOAT_EQ(item.input.intensity[0], 0.1f * static_cast<float>(k));
        EXPECT_FLOAT_EQ(item.input.intensity[2], 0.9f);
        EXPECT_LT(max_gap(item.input.points, f.scan[k]), 1e-6);
    }
}

TEST_F(Loaders, KittiFirstLastStepSelectScans) {
    const KittiFixture f = write_kitti(dir_.string());
    const DatasetInfo& d = dataset("kitti_odometry");
    const Params step = params("kitti_odometry", {{"root", f.root}, {"step", 2}});
    EXPECT_EQ(d.items(step), (std::vector<std::string>{"000000", "000002"}));
    const auto poses = d.poses(step);
    ASSERT_EQ(poses.size(), 2u);
    EXPECT_EQ(poses[1].matrix(), d.poses(params("kitti_odometry", {{"root", f.root}}))[2].matrix());
    EXPECT_TRUE(throws_with([&] { d.make(step, "000001", 0); }, {"000001", "not a selected scan"}));
    EXPECT_TRUE(throws_with([&] { d.make(step, "abc", 0); }, {"'abc'", f.root}));
    const Params mid = params("kitti_odometry", {{"root", f.root}, {"first", 1}, {"last", 1}});
    EXPECT_EQ(d.items(mid), (std::vector<std::string>{"000001"}));
    EXPECT_TRUE(throws_with(
        [&] {
            d.items(params("kitti_odometry", {{"root", f.root}, {"first", 5}}));
        },
        {"velodyne", "no scan"}));
    EXPECT_TRUE(throws_with(
        [&] {
            d.items(params("kitti_odometry", {{"root", f.root}, {"first", 2}, {"last", 1}}));
        },
        {"last"}));
}

TEST_F(Loaders, KittiWithoutPosesLoadsScansButCannotPair) {
    const KittiFixture f = write_kitti(dir_.string(), /*with_poses=*/false);
    const DatasetInfo& d = dataset("kitti_odometry");
    const Params p = params("kitti_odometry", {{"root", f.root}});
    ASSERT_EQ(d.items(p).size(), 3u);
    EXPECT_FALSE(d.make(p, "000001", 0).pose.has_value());
    EXPECT_TRUE(throws_with([&] { d.poses(p); }, {f.root + "/poses/00.txt", "pairs", "poses"}));
}

TEST_F(Loaders, KittiErrorsNameThePathAndLine) {
    const DatasetInfo& d = dataset("kitti_odometry");
    EXPECT_TRUE(throws_with(
        [&] {
            d.items(params("kitti_odometry", {{"root", path("none")}}));
        },
        {path("none"), "sequences/"}));
    const KittiFixture f = write_kitti(dir_.string());
    const Params p = params("kitti_odometry", {{"root", f.root}});
    EXPECT_TRUE(throws_with(
        [&] {
            d.items(params("kitti_odometry", {{"root", f.root}, {"sequence", "05"}}));
        },
        {f.root + "/sequences/05/velodyne"}));
    // A poses file too short for the scans, a malformed line, a missing calib.
    const std::string poses = f.root + "/poses/00.txt";
    test::write_text(poses, row_3x4(f.P[0]) + "\n" + row_3x4(f.P[1]) + "\n");
    EXPECT_TRUE(throws_with([&] { d.poses(p); }, {poses, "000002", "line 3"}));
    test::write_text(poses, row_3x4(f.P[0]) + "\n1 0 0 0 0 1 0 0 0 0 1\n" + row_3x4(f.P[2]));
    EXPECT_TRUE(throws_with([&] { d.poses(p); }, {poses + ": line 2", "12 numbers", "found 11"}));
    EXPECT_TRUE(throws_with([&] { d.make(p, "000000", 0); }, {poses + ": line 2"}));
    test::write_text(poses, row_3x4(f.P[0]) + "\n" + row_3x4(f.P[1]) + "\n" + row_3x4(f.P[2]));
    fs::remove(f.root + "/sequences/00/calib.txt");
    EXPECT_TRUE(throws_with([&] { d.poses(p); }, {f.root + "/sequences/00/calib.txt", "Tr"}));
    put("kitti/dataset/sequences/00/calib.txt", "P0: 1 0 0 0 0 1 0 0 0 0 1 0\nTr: 1 0 0\n");
    EXPECT_TRUE(throws_with([&] { d.poses(p); },
                            {f.root + "/sequences/00/calib.txt: line 2", "12 numbers"}));
    put("kitti/dataset/sequences/00/calib.txt", "P0: 1 0 0 0 0 1 0 0 0 0 1 0\n");
    EXPECT_TRUE(throws_with([&] { d.poses(p); }, {"calib.txt", "no 'Tr:' line"}));
}

// ---------------------------------------------------------------- 3DMatch / Redwood fragments

struct Fragments {
    std::vector<Pose> T_world;              // fragment frame -> world
    std::vector<std::vector<Vec3d>> local;  // points of each fragment in its own frame
    std::vector<Vec3d> world;               // the shared scene points
};

Fragments write_fragments(const std::string& dir, std::mt19937_64& rng) {
    Fragments f;
    for (int k = 0; k < 40; ++k)
        f.world.emplace_back(uniform01(rng) * 3, uniform01(rng) * 2, uniform01(rng) * 1.5);
    fs::create_directories(dir);
    for (int i = 0; i < 3; ++i) {
        f.T_world.push_back(random_pose(rng, 2.0));
        std::vector<Vec3d> pts;
        for (const auto& w : f.world) pts.push_back(f.T_world.back().inverse() * w);
        f.local.push_back(pts);
        write_cloud(dir + "/cloud_bin_" + std::to_string(i) + ".ply", cloud_of(pts));
    }
    return f;
}

// One gt.log block as the 3DMatch benchmark code writes it: registering source = cloud_bin_i
// onto target = cloud_bin_j gives T_j_i (Open3D's result.transformation), and the log stores its
// inverse (Open3D examples/python/benchmark/benchmark_ransac.py, FCGF scripts/benchmark_util.py).
std::string gt_block(const Fragments& f, int i, int j, int n) {
    const Pose T_j_i =
        f.T_world[static_cast<size_t>(j)].inverse() * f.T_world[static_cast<size_t>(i)];
    return std::to_string(i) + "\t" + std::to_string(j) + "\t" + std::to_string(n) + "\n" +
           rows_4x4(T_j_i.inverse().matrix());
}

TEST_F(Loaders, FragmentsTabMapsBOntoA) {
    std::mt19937_64 rng(3);
    const std::string dir = path("7-scenes-redkitchen");
    const Fragments f = write_fragments(dir, rng);
    put("7-scenes-redkitchen-evaluation/gt.log",
        gt_block(f, 0, 1, 3) + gt_block(f, 0, 2, 3) + gt_block(f, 1, 2, 3));
    const DatasetInfo& d = dataset("fragments_3dmatch");
    EXPECT_TRUE(d.is_loader());
    const Params p =
        params("fragments_3dmatch",
               {{"root", dir}, {"gt_log", "../7-scenes-redkitchen-evaluation/gt.log"}});
    ASSERT_EQ(d.items(p), (std::vector<std::string>{"0-1", "0-2", "1-2"}));
    for (const auto& id : d.items(p)) {
        SCOPED_TRACE(id);
        const DatasetItem item = d.make(p, id, 5);
        ASSERT_TRUE(item.is_pair());
        ASSERT_TRUE(item.T_ab.has_value());
        const size_t i = static_cast<size_t>(id[0] - '0'), j = static_cast<size_t>(id[2] - '0');
        EXPECT_LT(max_gap(item.input.points, f.local[i]), 1e-5);     // A = cloud_bin_i
        EXPECT_LT(max_gap(item.input_b->points, f.local[j]), 1e-5);  // B = cloud_bin_j
        // T_ab maps B's points onto the same scene points in A.
        double worst = 0.0;
        for (size_t k = 0; k < f.world.size(); ++k)
            worst = std::max(worst, (*item.T_ab * item.input_b->points[k].cast<double>() -
                                     item.input.points[k].cast<double>())
                                        .norm());
        EXPECT_LT(worst, 1e-5);
        EXPECT_TRUE(seed_is_ignored(d, p, id));
    }
}

TEST_F(Loaders, FragmentsGtLogErrorsNameFileAndLine) {
    std::mt19937_64 rng(4);
    const std::string dir = path("frags");
    const Fragments f = write_fragments(dir, rng);
    const DatasetInfo& d = dataset("fragments_3dmatch");
    const Params p = params("fragments_3dmatch", {{"root", dir}});
    const std::string log = dir + "/gt.log";
    EXPECT_TRUE(throws_with([&] { d.items(p); }, {log, "not found", "gt.log"}));
    const std::string good = gt_block(f, 0, 1, 3);
    test::write_text(log, good + "0 2 3\n1 0 0 0\n0 1 0 0\n0 0 1 0\n");
    EXPECT_TRUE(throws_with([&] { d.items(p); }, {log + ": line 10", "end of file", "row 4"}));
    test::write_text(log, good + "0 2\n");
    EXPECT_TRUE(throws_with([&] { d.items(p); }, {log + ": line 6", "'i j n'"}));
    test::write_text(log, good + "0 2 3\n1 0 0 0\n0 1 x 0\n0 0 1 0\n0 0 0 1\n");
    EXPECT_TRUE(throws_with([&] { d.items(p); }, {log + ": line 8", "'x'"}));
    test::write_text(log, good + "0 2 3\n1 0 0 0\n0 1 0 0 0\n0 0 1 0\n0 0 0 1\n");
    EXPECT_TRUE(throws_with([&] { d.items(p); }, {log + ": line 8", "4 numbers"}));
    test::write_text(log, good + "0 2 3\n2 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n");
    EXPECT_TRUE(throws_with([&] { d.items(p); }, {log + ": line 6", "not a rotation"}));
    test::write_text(log, good + "0 5 6\n1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n");
    EXPECT_TRUE(throws_with([&] { d.items(p); }, {log + ": line 6", dir + "/cloud_bin_5.ply"}));
    test::write_text(log, good + good);
    EXPECT_TRUE(throws_with([&] { d.items(p); }, {log + ": line 6", "twice"}));
    EXPECT_TRUE(throws_with(
        [&] {
            d.items(params("fragments_3dmatch", {{"root", path("nope")}}));
        },
        {path("nope")}));
}

// ---------------------------------------------------------------- ModelNet40

const char* kCubeFaces = "4 0 1 2 3\n4 4 7 6 5\n4 0 4 5 1\n4 1 5 6 2\n4 2 6 7 3\n4 3 7 4 0\n";

// A 2 x 2 x 2 box at `origin` as OFF text (quads), the counts glued to 'OFF' when `glued`.
std::string cube_off(const Vec3d& origin, double size, bool glued) {
    std::string s = glued ? "OFF8 6 0\n" : "OFF\n8 6 0\n";
    for (int k = 0; k < 8; ++k) {
        const int x = (k == 1 || k == 2 || k == 5 || k == 6),
                  y = (k == 2 || k == 3 || k == 6 || k == 7), z = k >= 4;
        s += fmt(origin.x() + size * x) + " " + fmt(origin.y() + size * y) + " " +
             fmt(origin.z() + size * z) + "\n";
    }
    return s + kCubeFaces;
}

TEST_F(Loaders, ModelNetLayoutClassesSplitsAndGluedOff) {
    put("ModelNet40/chair/test/chair_0002.off", cube_off(Vec3d(10, 0, 0), 4.0, false));
    put("ModelNet40/chair/test/chair_0001.off", cube_off(Vec3d(0, 0, 0), 2.0, true));
    put("ModelNet40/chair/train/chair_0003.off", cube_off(Vec3d(0, 0, 0), 1.0, true));
    put("ModelNet40/table/test/table_0001.off", cube_off(Vec3d(-5, 5, 5), 0.5, true));
    put("ModelNet40/README.txt", "not a class\n");
    const DatasetInfo& d = dataset("modelnet40");
    EXPECT_TRUE(d.is_loader());
    const std::string root = path("ModelNet40");
    EXPECT_EQ(
        d.items(params("modelnet40", {{"root", root}})),
        (std::vector<std::string>{"chair/chair_0001", "chair/chair_0002", "table/table_0001"}));
    EXPECT_EQ(d.items(params("modelnet40", {{"root", root}, {"per_class", 1}})),
              (std::vector<std::string>{"chair/chair_0001", "table/table_0001"}));
    EXPECT_EQ(d.items(params("modelnet40", {{"root", root}, {"classes", "table"}})),
              (std::vector<std::string>{"table/table_0001"}));
    EXPECT_EQ(d.items(params("modelnet40", {{"root", root}, {"split", "train"}})),
              (std::vector<std::string>{"chair/chair_0003"}));
    EXPECT_TRUE(throws_with(
        [&] {
            d.items(params("modelnet40", {{"root", root}, {"classes", "chair,sofa"}}));
        },
        {root + "/sofa/test", "class 'sofa'"}));

    // The glued file reads (12 triangles), normalised into the unit sphere about its centroid.
    const Params p = params("modelnet40", {{"root", root}, {"points", 500}});
    const DatasetItem item = d.make(p, "chair/chair_0001", 1);
    ASSERT_TRUE(item.mesh);
    EXPECT_EQ(item.mesh->vertices.size(), 8u);
    EXPECT_EQ(item.mesh->triangles.size(), 12u);
    for (const auto& v : item.mesh->vertices) EXPECT_NEAR(v.norm(), 1.0, 1e-6);
    EXPECT_EQ(item.input.size(), 500u);
    EXPECT_TRUE(item.input.has_normals());
    const MeshBvh bvh(*item.mesh);
    for (const auto& q : item.input.points) ASSERT_LT(bvh.closest(q.cast<double>()).dist, 1e-6);
    // Unnormalised: the box as written (corner 0, edge 2).
    const auto raw =
        d.make(params("modelnet40", {{"root", root}, {"normalize", false}}), "chair/chair_0001", 1);
    for (const auto& q : raw.input.points)
        ASSERT_TRUE((q.array() >= -1e-6f).all() && (q.array() <= 2.0f + 1e-6f).all());
    // Loaders ignore the run seed; sample_seed changes the sample.
    EXPECT_EQ(d.make(p, "chair/chair_0001", 2).input.points, item.input.points);
    const auto other =
        d.make(params("modelnet40", {{"root", root}, {"points", 500}, {"sample_seed", 1}}),
               "chair/chair_0001", 1);
    EXPECT_NE(other.input.points, item.input.points);
    // table_0001 is the same box, smaller and elsewhere: normalised, the two meshes coincide, so
    // only the item id (which seeds the sample) can make the samples differ.
    const auto twin = d.make(p, "table/table_0001", 1);
    for (size_t k = 0; k < 8; ++k)
        EXPECT_LT((twin.mesh->vertices[k] - item.mesh->vertices[k]).norm(), 1e-5f);
    double mean_gap = 0.0;
    for (size_t k = 0; k < item.input.size(); ++k)
        mean_gap += (twin.input.points[k] - item.input.points[k]).norm() / item.input.size();
    EXPECT_GT(mean_gap, 0.3);
    EXPECT_TRUE(seed_is_ignored(d, p, "table/table_0001"));
}

TEST_F(Loaders, ModelNetPairsAreRotatedCopies) {
    put("ModelNet40/chair/test/chair_0001.off", cube_off(Vec3d(0, 0, 0), 2.0, true));
    const DatasetInfo& d = dataset("modelnet40");
    const Params p = params("modelnet40", {{"root", path("ModelNet40")},
                                           {"points", 300},
                                           {"pairs", true},
                                           {"max_rotation_deg", 45.0}});
    const DatasetItem item = d.make(p, "chair/chair_0001", 0);
    ASSERT_TRUE(item.is_pair());
    ASSERT_TRUE(item.T_ab && item.mesh);
    EXPECT_LE(Eigen::AngleAxisd(item.T_ab->rotation()).angle(),
              45.0 * 3.141592653589793 / 180.0 + 1e-12);
    const MeshBvh bvh(*item.mesh);
    for (const auto& q : item.input_b->points)
        ASSERT_LT(bvh.closest(*item.T_ab * q.cast<double>()).dist, 1e-5);
}

TEST_F(Loaders, GluedOffErrorsNameTheOriginalFileAndLine) {
    const std::string bad =
        put("ModelNet40/chair/test/chair_0001.off", "OFF3 1 0\n0 0 0\n1 zero 0\n0 1 0\n3 0 1 2\n");
    const DatasetInfo& d = dataset("modelnet40");
    EXPECT_TRUE(throws_with(
        [&] {
            d.make(params("modelnet40", {{"root", path("ModelNet40")}}), "chair/chair_0001", 0);
        },
        {bad + ": line 3", "zero"}));
    const std::string ok = put("plain.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
    EXPECT_EQ(read_mesh(ok).triangles.size(), 1u);
    const std::string not_off = put("x.off", "OFX 3 1 0\n");
    EXPECT_TRUE(throws_with([&] { read_mesh(not_off); }, {not_off, "OFF"}));
}

// ---------------------------------------------------------------- PU-GAN / PU1K folders

TEST_F(Loaders, PuFolderMatchesGtAndMeshByStem) {
    // The PU1K layout.
    const std::string base = "PU1K/test/";
    for (const char* stem : {"camel", "cow"}) {
        const std::string s = stem;
        put(base + "input_2048/input_2048/" + s + ".xyz",
            s == "camel" ? "0 0 0\n1 0 0\n0 1 0\n" : "0 0 1\n0 0 2\n");
        put(base + "input_2048/gt_8192/" + s + ".xyz",
            s == "camel" ? "0 0 0 0 0 1\n0.5 0 0 0 0 1\n1 0 0 0 0 1\n0 1 0 0 0 1\n" : "0 0 3\n");
        put(base + "original_meshes/" + s + ".off", cube_off(Vec3d(0, 0, 0), 1.0, s == "cow"));
    }
    put(base + "input_2048/input_2048/readme.md", "ignored\n");
    const DatasetInfo& d = dataset("pu_folder");
    EXPECT_TRUE(d.is_loader());
    const Params p = params("pu_folder", {{"input_dir", path(base + "input_2048/input_2048")},
                                          {"gt_dir", path(base + "input_2048/gt_8192")},
                                          {"mesh_dir", path(base + "original_meshes")}});
    ASSERT_EQ(d.items(p), (std::vector<std::string>{"camel", "cow"}));
    const DatasetItem camel = d.make(p, "camel", 0);
    EXPECT_EQ(camel.input.size(), 3u);
    EXPECT_EQ(camel.gt.size(), 4u);
    EXPECT_TRUE(camel.gt.has_normals());
    EXPECT_EQ(camel.gt.points[1], Vec3f(0.5f, 0, 0));
    ASSERT_TRUE(camel.mesh);
    EXPECT_EQ(camel.mesh->triangles.size(), 12u);
    const DatasetItem cow = d.make(p, "cow", 0);
    EXPECT_EQ(cow.input.points[1], Vec3f(0, 0, 2));
    EXPECT_EQ(cow.gt.points[0], Vec3f(0, 0, 3));
    ASSERT_TRUE(cow.mesh);  // the glued OFF reads too
    // Input only: no gt, no mesh.
    const auto bare = d.make(
        params("pu_folder", {{"input_dir", path(base + "input_2048/input_2048")}}), "cow", 0);
    EXPECT_TRUE(bare.gt.empty());
    EXPECT_FALSE(bare.mesh);
    // A stem without ground truth: the error names the input and the missing file.
    fs::remove(path(base + "input_2048/gt_8192/cow.xyz"));
    EXPECT_TRUE(throws_with([&] { d.items(p); },
                            {path(base + "input_2048/gt_8192/cow.xyz"),
                             path(base + "input_2048/input_2048/cow.xyz"), "ground truth"}));
    fs::remove(path(base + "original_meshes/camel.off"));
    EXPECT_TRUE(throws_with(
        [&] {
            d.make(params("pu_folder", {{"input_dir", path(base + "input_2048/input_2048")},
                                        {"mesh_dir", path(base + "original_meshes")}}),
                   "camel", 0);
        },
        {path(base + "original_meshes/camel.off"), path(base + "input_2048/input_2048/camel.xyz"),
         "mesh"}));
    EXPECT_TRUE(throws_with(
        [&] {
            d.items(params("pu_folder", {{"input_dir", path("none")}}));
        },
        {path("none"), ".xyz"}));
    EXPECT_TRUE(throws_with([&] { d.items(params("pu_folder", json::object())); }, {"input_dir"}));
}

// ---------------------------------------------------------------- cloud_folder and poses files

struct Views {
    std::vector<std::string> names;
    std::vector<Pose> T;
    std::vector<std::vector<Vec3d>> local;
    Vec3d world = Vec3d(0.3, -2.0, 1.25);
};

// Three clouds in three formats, each holding the world point as point 0 in its own frame.
Views write_views(const std::string& dir) {
    std::mt19937_64 rng(8);
    Views v;
    v.names = {"scan_a.ply", "scan_b.pcd", "scan_c.xyz"};
    fs::create_directories(dir);
    for (const auto& name : v.names) {
        v.T.push_back(random_pose(rng, 5.0));
        v.local.push_back({v.T.back().inverse() * v.world, Vec3d(1, 2, 3), Vec3d(-1, 0.5, 2)});
        write_cloud(dir + "/" + name, cloud_of(v.local.back()));
    }
    test::write_text(dir + "/notes.txt", "not a cloud\n");
    return v;
}

TEST_F(Loaders, CloudFolderReadsSortedFilesAndEveryPosesFormat) {
    const std::string dir = path("views");
    const Views v = write_views(dir);
    const DatasetInfo& d = dataset("cloud_folder");
    EXPECT_TRUE(d.is_loader());
    const Params bare = params("cloud_folder", {{"root", dir}});
    ASSERT_EQ(d.items(bare), v.names);
    EXPECT_FALSE(d.make(bare, "scan_b.pcd", 0).pose.has_value());
    EXPECT_TRUE(throws_with([&] { d.poses(bare); }, {dir, "poses"}));
    EXPECT_EQ(d.items(params("cloud_folder", {{"root", dir}, {"pattern", "*.pcd, scan_?.xyz"}})),
              (std::vector<std::string>{"scan_b.pcd", "scan_c.xyz"}));

    std::string kitti, four, named;
    for (size_t k = 0; k < 3; ++k) kitti += row_3x4(v.T[k]) + "\n";
    for (size_t k = 0; k < 3; ++k) four += rows_4x4(v.T[k].matrix(), " ") + "\n";
    // Named lines in another order, with and without extensions, commas and a comment.
    named = "# name then 4x4\nscan_c.xyz " + rows_4x4(v.T[2].matrix(), ", ") + "\n" + "scan_a " +
            row_3x4(v.T[0]) + "\n\nscan_b.pcd " + rows_4x4(v.T[1].matrix(), " ") +
            "  # trailing comment\n";
    for (const auto& [file, text] : std::vector<std::pair<std::string, std::string>>{
             {"poses_kitti.txt", kitti}, {"poses_4x4.txt", four}, {"named.txt", named}}) {
        SCOPED_TRACE(file);
        put("views/" + file, text);
        const Params p = params("cloud_folder", {{"root", dir}, {"poses", file}});
        ASSERT_EQ(d.items(p), v.names);
        const auto poses = d.poses(p);
        ASSERT_EQ(poses.size(), 3u);
        for (size_t k = 0; k < 3; ++k) {
            EXPECT_LT((poses[k].matrix() - v.T[k].matrix()).cwiseAbs().maxCoeff(), 1e-12);
            const auto item = d.make(p, v.names[k], 0);
            ASSERT_TRUE(item.pose.has_value());
            EXPECT_EQ(item.pose->matrix(), poses[k].matrix());
            EXPECT_LT(max_gap(item.input.points, v.local[k]), 1e-5);
            EXPECT_LT((*item.pose * item.input.points[0].cast<double>() - v.world).norm(), 1e-5);
        }
    }
    // A poses file matching the pattern is not taken for a cloud; an absolute path works too.
    put("views/poses.xyz", kitti);
    const Params self = params(
        "cloud_folder",
        {{"root", dir}, {"pattern", "*.xyz,*.ply,*.pcd"}, {"poses", path("views/poses.xyz")}});
    EXPECT_EQ(d.items(self), v.names);
}

TEST_F(Loaders, MalformedPosesFilesNameFileLineAndWhatWasExpected) {
    const std::string dir = path("views");
    const Views v = write_views(dir);
    const DatasetInfo& d = dataset("cloud_folder");
    const std::string a = row_3x4(v.T[0]), b = row_3x4(v.T[1]), c = row_3x4(v.T[2]);
    struct Case {
        std::string text;
        std::vector<std::string> pieces;
    };
    const std::vector<Case> cases = {
        {a + "\n" + b + " 7\n" + c + "\n", {"line 2", "12 numbers", "16", "found 13"}},
        {a + "\n1 0 0 0 0 1 0 0 0 0 1 zero\n" + c + "\n", {"line 2", "'zero'", "number"}},
        {a + "\n1 0 0 0 0 1 0 0 0 0 1 nan\n" + c + "\n", {"line 2", "'nan'", "finite number"}},
        {a + "\n" + b + "\n# comment\n1 0 0 0 0 2 0 0 0 0 1 0\n",
         {"line 4", "not a rotation", "1e-4"}},
        {a + "\n" + b + "\n-1 0 0 0 0 1 0 0 0 0 1 0\n", {"line 3", "reflection"}},
        {a + "\n" + b + "\n1 0 0 0 0 1 0 0 0 0 1 0 0 0 1 1\n", {"line 3", "last row", "0 0 0 1"}},
        {a + "\n" + b + "\n",
         {"line 2", "ends after 2 poses", "3 matching cloud files", "scan_c.xyz"}},
        {a + "\n" + b + "\n" + c + "\n" + c + "\n", {"line 4", "pose 4", "only 3"}},
        {"scan_a.ply " + a + "\n" + b + "\nscan_c " + c + "\n",
         {"line 2", "no file name", "line 1"}},
        {a + "\nscan_b.pcd " + b + "\n", {"line 2", "file name", "line 1"}},
        {"scan_a " + a + "\nscan_x " + b + "\nscan_c " + c + "\n",
         {"line 2", "'scan_x'", "not a matching cloud file"}},
        {"scan_a " + a + "\nscan_b " + b + "\nscan_b.pcd " + c + "\n", {"line 3", "already"}},
        {"scan_a " + a + "\nscan_a " + b + "\n", {"line 2", "'scan_a' already has a pose"}},
        {"scan_a " + a + "\nscan_c " + c + "\n", {"no pose for scan_b.pcd"}},
        {"# nothing\n\n", {"no pose"}},
    };
    for (size_t k = 0; k < cases.size(); ++k) {
        SCOPED_TRACE(k);
        const std::string file = put("views/bad" + std::to_string(k) + ".txt", cases[k].text);
        const Params p = params("cloud_folder", {{"root", dir}, {"poses", file}});
        std::vector<std::string> pieces = cases[k].pieces;
        // Every message names the poses file (with the line when there is one).
        const bool has_line = pieces[0].rfind("line ", 0) == 0;
        pieces[0] = has_line ? file + ": " + pieces[0] : pieces[0];
        if (!has_line) pieces.push_back(file);
        auto check = [&](const std::function<void()>& fn) {
            try {
                fn();
                ADD_FAILURE() << "did not throw";
            } catch (const Error& e) {
                for (const auto& piece : pieces)
                    EXPECT_NE(std::string(e.what()).find(piece), std::string::npos)
                        << "message \"" << e.what() << "\" lacks \"" << piece << "\"";
            }
        };
        check([&] { d.items(p); });
        check([&] { d.poses(p); });
    }
    EXPECT_TRUE(throws_with(
        [&] {
            d.items(params("cloud_folder", {{"root", dir}, {"poses", "absent.txt"}}));
        },
        {dir + "/absent.txt", "not found", "poses file"}));
    EXPECT_TRUE(throws_with(
        [&] {
            d.items(params("cloud_folder", {{"root", path("no")}}));
        },
        {path("no"), "not found"}));
}

TEST(LoaderHelpers, GlobMatch) {
    EXPECT_TRUE(glob_match("*.ply", "a.ply"));
    EXPECT_TRUE(glob_match("*.ply", ".ply"));
    EXPECT_FALSE(glob_match("*.ply", "a.ply.bak"));
    EXPECT_TRUE(glob_match("scan_??.*", "scan_01.pcd"));
    EXPECT_FALSE(glob_match("scan_??.*", "scan_1.pcd"));
    EXPECT_TRUE(glob_match("a*b*c", "aXXbYYbc"));
    EXPECT_FALSE(glob_match("a*b*c", "aXXbYYbd"));
    EXPECT_TRUE(glob_match("*", ""));
    EXPECT_EQ(split_list(" a, b ,,c "), (std::vector<std::string>{"a", "b", "c"}));
}

}  // namespace
}  // namespace pcb
