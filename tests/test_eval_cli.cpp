// `pcbench eval` (PCB_CLI as a subprocess) on files written here: transform metrics from 4x4
// text matrices, repeatability from keypoint files, surface metrics against an .off mesh, and the
// errors for missing or malformed inputs; plus read_pose_matrix / write_pose_matrix (PoseIo*).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "core/error.hpp"
#include "core/params.hpp"
#include "core/pose_io.hpp"
#include "core/registry.hpp"
#include "test_util.hpp"

namespace pcb {
namespace {

using test::CommandResult;
constexpr double kPi = 3.14159265358979323846;
double rad(double deg) { return deg * kPi / 180; }
bool has(const std::string& s, const std::string& part) {
    return s.find(part) != std::string::npos;
}

// The square [0,1]^2 at z = 0 as two triangles.
const char* kSquareOff = "OFF\n4 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n3 0 2 3\n";

class EvalCli : public test::TempDirTest {
protected:
    static CommandResult cli(std::vector<std::string> args) {
        args.insert(args.begin(), {PCB_CLI, "eval"});
        return test::run_command(args);
    }
    // Runs eval; expects success and exactly one JSON object (one line) on stdout.
    static json eval(const std::vector<std::string>& args) {
        const CommandResult r = cli(args);
        EXPECT_EQ(r.status, 0) << r.output;
        EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
        try {
            const json j = json::parse(r.out);
            EXPECT_TRUE(j.is_object()) << r.out;
            return j;
        } catch (const std::exception& e) {
            ADD_FAILURE() << "stdout is not one JSON value: " << e.what() << "\n" << r.out;
            return json::object();
        }
    }
    // Runs eval; expects a failure whose stderr names every part, and nothing on stdout.
    // Errors exit 1 (main.cpp), command-line errors (CLI11 checks, e.g. a missing file) too.
    static void fails(const std::vector<std::string>& args, const std::vector<std::string>& parts,
                      int status = 1) {
        const CommandResult r = cli(args);
        EXPECT_EQ(r.status, status) << r.output;
        EXPECT_TRUE(r.out.empty()) << r.out;
        for (const auto& p : parts) EXPECT_TRUE(has(r.err, p)) << "'" << p << "' not in: " << r.err;
    }
    std::string matrix(const std::string& name, const Eigen::Matrix4d& m) const {
        std::ostringstream s;
        s.precision(17);
        for (int r = 0; r < 4; ++r)
            s << m(r, 0) << " " << m(r, 1) << " " << m(r, 2) << " " << m(r, 3) << "\n";
        return write_file(name, s.str());
    }
    std::string points(const std::string& name, const std::vector<Vec3d>& pts) const {
        std::ostringstream s;
        s.precision(17);
        for (const auto& p : pts) s << p.x() << " " << p.y() << " " << p.z() << "\n";
        return write_file(name, s.str());
    }
};

Eigen::Matrix4d pose(const Eigen::Matrix3d& R, const Vec3d& t) {
    Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
    m.topLeftCorner<3, 3>() = R, m.topRightCorner<3, 1>() = t;
    return m;
}
Eigen::Matrix3d rot(double deg, const Vec3d& axis) {
    return Eigen::AngleAxisd(rad(deg), axis.normalized()).toRotationMatrix();
}
double num(const json& j, const std::string& key) {
    if (!j.contains(key) || !j[key].is_number()) {
        ADD_FAILURE() << "no number " << key << " in " << j.dump();
        return NAN;
    }
    return j[key].get<double>();
}

TEST_F(EvalCli, TransformErrorByHand) {
    const std::string I = matrix("gt.txt", Eigen::Matrix4d::Identity());
    // 3 deg about z and 1 m along x: rte 1, rre 3, Euler (3, 0, 0), a success at 2 m / 5 deg.
    const std::string est = matrix("est.txt", pose(rot(3, Vec3d::UnitZ()), Vec3d(1, 0, 0)));
    json j = eval({"transform_error", "--t-est", est, "--t-gt", I});
    EXPECT_NEAR(num(j, "rte_m"), 1.0, 1e-12);
    EXPECT_NEAR(num(j, "rre_deg"), 3.0, 1e-9);
    EXPECT_NEAR(num(j, "rre_euler_sum_deg"), 3.0, 1e-9);
    EXPECT_EQ(num(j, "success"), 1.0);
    EXPECT_EQ(num(j, "fail_pct"), 0.0);
    EXPECT_NEAR(num(j, "rte_m_ok"), 1.0, 1e-12);
    EXPECT_NEAR(num(j, "rre_deg_ok"), 3.0, 1e-9);
    // A stricter threshold makes it a failure: the *_ok values disappear.
    j = eval({"transform_error", "--t-est", est, "--t-gt", I, "-p", "trans_threshold_m=0.5"});
    EXPECT_EQ(num(j, "success"), 0.0);
    EXPECT_EQ(num(j, "fail_pct"), 100.0);
    EXPECT_FALSE(j.contains("rte_m_ok") || j.contains("rre_deg_ok")) << j.dump();
    // T_est = T_gt * Rz(3 deg): R_gt^T R_est = Rz(3 deg), same translation.
    const Eigen::Matrix4d gt = pose(rot(30, Vec3d::UnitX()), Vec3d(2, -1, 0.5));
    j = eval({"transform_error", "--t-est",
              matrix("est2.txt", gt * pose(rot(3, Vec3d::UnitZ()), Vec3d::Zero())), "--t-gt",
              matrix("gt2.txt", gt)});
    EXPECT_NEAR(num(j, "rte_m"), 0.0, 1e-12);
    EXPECT_NEAR(num(j, "rre_deg"), 3.0, 1e-9);
    EXPECT_NEAR(num(j, "rre_euler_sum_deg"), 3.0, 1e-9);
    // R = Rz(10) Ry(-20) Rx(5): Euler sum 35 deg; geodesic angle from the axis-angle form.
    const Eigen::Matrix3d R =
        rot(10, Vec3d::UnitZ()) * rot(-20, Vec3d::UnitY()) * rot(5, Vec3d::UnitX());
    j = eval(
        {"transform_error", "--t-est", matrix("est3.txt", pose(R, Vec3d::Zero())), "--t-gt", I});
    EXPECT_NEAR(num(j, "rre_euler_sum_deg"), 35.0, 1e-9);
    EXPECT_NEAR(num(j, "rre_deg"), Eigen::AngleAxisd(R).angle() * 180 / kPi, 1e-9);
    EXPECT_EQ(num(j, "fail_pct"), 100.0);
}

TEST_F(EvalCli, RmsDeviationByHand) {
    const std::string src = points("src.xyz", {{0, 0, 0}, {1, 2, 3}, {-1, 0.5, 2}, {4, -2, 1}});
    // Pure translation t after T_gt: T_est T_gt^-1 = translation t, A = 0, E = |t| = 1.3.
    const Eigen::Matrix4d gt = pose(rot(40, Vec3d(1, 1, 0)), Vec3d(5, 0, -2));
    const Eigen::Matrix4d est = pose(Eigen::Matrix3d::Identity(), Vec3d(0.3, -0.4, 1.2)) * gt;
    json j = eval({"rms_deviation_m", "--t-est", matrix("est.txt", est), "--t-gt",
                   matrix("gt.txt", gt), "--cloud", src});
    EXPECT_NEAR(num(j, "rms_deviation_m"), 1.3, 1e-9);
    // Rz(90) about the origin, source = the 6 unit axis points (c = 0, R = 1):
    // A = Rz - I, trace(A^T A) = 4 (1 - cos 90) = 4, E^2 = 4 / 5.
    const std::string axes =
        points("axes.xyz", {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}});
    j = eval({"rms_deviation_m", "--t-est",
              matrix("rz.txt", pose(rot(90, Vec3d::UnitZ()), Vec3d::Zero())), "--t-gt",
              matrix("id.txt", Eigen::Matrix4d::Identity()), "--cloud", axes});
    EXPECT_NEAR(num(j, "rms_deviation_m"), std::sqrt(0.8), 1e-9);
    fails({"rms_deviation_m", "--t-est", path("rz.txt"), "--t-gt", path("id.txt")},
          {"source cloud"});
}

TEST_F(EvalCli, MalformedMatrixFilesNameTheFile) {
    const std::string good = matrix("good.txt", Eigen::Matrix4d::Identity());
    const std::string fifteen = write_file("fifteen.txt", "1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0\n");
    const std::string word = write_file("word.txt", "1 0 0 0\n0 1 0 0\n0 0 1 abc\n0 0 0 1\n");
    const std::string last = write_file("last.txt", "1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 1 1\n");
    const std::string scale = write_file("scale.txt", "2 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n");
    const std::string mirror = write_file("mirror.txt", "-1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n");
    fails({"transform_error", "--t-est", fifteen, "--t-gt", good}, {fifteen, "16", "15"});
    fails({"transform_error", "--t-est", good, "--t-gt", word}, {word, "line 3", "abc"});
    fails({"transform_error", "--t-est", last, "--t-gt", good}, {last, "last row"});
    fails({"transform_error", "--t-est", scale, "--t-gt", good}, {scale, "rotation"});
    fails({"transform_error", "--t-est", mirror, "--t-gt", good}, {mirror, "rotation"});
    fails({"repeatability", "--kp-a", points("a.xyz", {{0, 0, 0}}), "--kp-b", path("a.xyz"),
           "--t-ab", word},
          {word, "line 3"});
}

// K_A = (0,0,0), (1,0,0), (0,1,0), (5,5,5); T_AB = +10 m in x; K_B mapped into A:
// (0.1,0,0), (1,0.3,0), (0,1,0.6) -> distances 0.1, 0.3, 0.6 to the first three; eps 0.5 -> 2/4.
class EvalCliKeypoints : public EvalCli {
protected:
    void SetUp() override {
        EvalCli::SetUp();
        kp_a_ = points("kp_a.xyz", {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {5, 5, 5}});
        kp_b_ = points("kp_b.xyz", {{-9.9, 0, 0}, {-9, 0.3, 0}, {-10, 1, 0.6}});
        t_ab_ = matrix("t_ab.txt", pose(Eigen::Matrix3d::Identity(), Vec3d(10, 0, 0)));
    }
    std::string kp_a_, kp_b_, t_ab_;
};

TEST_F(EvalCliKeypoints, RepeatabilityByHand) {
    json j = eval({"repeatability", "--kp-a", kp_a_, "--kp-b", kp_b_, "--t-ab", t_ab_});
    EXPECT_EQ(j.size(), 1u) << j.dump();
    EXPECT_NEAR(num(j, "repeatability"), 0.5, 1e-12);
    j = eval({"repeatability", "--kp-a", kp_a_, "--kp-b", kp_b_, "--t-ab", t_ab_, "-p", "eps=0.7"});
    EXPECT_NEAR(num(j, "repeatability"), 0.75, 1e-12);
    fails({"repeatability", "--kp-a", kp_a_, "--kp-b", kp_b_}, {"T_AB"});
}

// Cloud B mapped: (0,0,0), (1,0,0), (0,1,0.3): the first three keypoints of A are visible
// (visible_radius 0.5), two of them repeatable -> 2/3.
TEST_F(EvalCliKeypoints, RepeatabilityVisibleByHand) {
    const std::string cloud_b = points("cloud_b.xyz", {{-10, 0, 0}, {-9, 0, 0}, {-10, 1, 0.3}});
    const json j = eval({"repeatability_visible", "--kp-a", kp_a_, "--kp-b", kp_b_, "--t-ab", t_ab_,
                         "--cloud-b", cloud_b});
    EXPECT_NEAR(num(j, "repeatability_visible"), 2.0 / 3, 1e-12);
    EXPECT_EQ(num(j, "repeatability_abs"), 2.0);
    EXPECT_EQ(num(j, "visible_keypoints"), 3.0);
    fails({"repeatability_visible", "--kp-a", kp_a_, "--kp-b", kp_b_, "--t-ab", t_ab_}, {"cloud"});
}

// Distances to the square: 0.1 (above), 0.2 (below), 1.0 (beside, closest (1, 0.5, 0)).
TEST_F(EvalCli, DeviationAgainstOffMesh) {
    const std::string mesh = write_file("square.off", kSquareOff);
    const std::string pred = points("p.xyz", {{0.5, 0.5, 0.1}, {0.2, 0.3, -0.2}, {2, 0.5, 0}});
    const json j = eval({"deviation", "--pred", pred, "--mesh", mesh});
    const double mean = 1.3 / 3;
    const double sd = std::sqrt(
        (std::pow(0.1 - mean, 2) + std::pow(0.2 - mean, 2) + std::pow(1.0 - mean, 2)) / 3);
    EXPECT_NEAR(num(j, "deviation_mean"), mean, 1e-7);
    EXPECT_NEAR(num(j, "deviation_std"), sd, 1e-7);
    EXPECT_NEAR(num(j, "deviation_max"), 1.0, 1e-7);
}

// P = (0,0,0), (1,0,0); G = (0,0,0.4), (5,0,0): d(p,G) = 0.4, 1.08; d(g,P) = 0.4, 4.
TEST_F(EvalCli, FscoreValueNamesCarryTau) {
    const std::string p = points("p.xyz", {{0, 0, 0}, {1, 0, 0}});
    const std::string g = points("g.xyz", {{0, 0, 0.4}, {5, 0, 0}});
    json j = eval({"fscore", "--pred", p, "--gt", g, "-p", "tau=0.5"});
    EXPECT_EQ(j.size(), 3u) << j.dump();
    EXPECT_NEAR(num(j, "precision@0.5"), 0.5, 1e-12);
    EXPECT_NEAR(num(j, "recall@0.5"), 0.5, 1e-12);
    EXPECT_NEAR(num(j, "fscore@0.5"), 0.5, 1e-12);
    j = eval({"fscore", "--pred", p, "--gt", g, "--param", "tau=0.25"});
    EXPECT_EQ(num(j, "fscore@0.25"), 0.0);
    // The name carries tau in one canonical spelling, however it was written: a real (4 and
    // 4.0 -> "4.0"), shortest round-trip digits (1e-2 -> "0.01").
    j = eval({"fscore", "--pred", p, "--gt", g, "-p", "tau=4"});
    EXPECT_EQ(j, eval({"fscore", "--pred", p, "--gt", g, "-p", "tau=4.0"}));
    EXPECT_NEAR(num(j, "fscore@4.0"), 1.0, 1e-12);  // precision 1, recall 1
    j = eval({"fscore", "--pred", p, "--gt", g, "-p", "tau=1e-2"});
    EXPECT_EQ(num(j, "fscore@0.01"), 0.0);
}

TEST_F(EvalCli, WiringNucOnOffMesh) {
    const std::string mesh = write_file("square.off", kSquareOff);
    std::vector<Vec3d> grid;
    for (int i = 0; i < 50; ++i)
        for (int k = 0; k < 50; ++k) grid.emplace_back((i + 0.5) / 50, (k + 0.5) / 50, 0);
    const std::string pred = points("grid.xyz", grid);
    const std::vector<std::string> args = {"nuc",     "--pred", pred,        "--mesh", mesh, "-p",
                                           "p=0.004", "-p",     "disks=500", "--seed", "3"};
    const json j = eval(args);
    EXPECT_EQ(j.size(), 1u) << j.dump();
    const double v = num(j, "nuc@0.004");
    EXPECT_GT(v, 0.0);
    EXPECT_LT(v, 0.5);         // a grid: only the disks cut by the border deviate
    EXPECT_EQ(eval(args), j);  // seeded
    // The same value as the metric called in process with the same inputs and seed.
    Mesh m;
    m.vertices = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
    m.triangles = {{0, 1, 2}, {0, 2, 3}};
    Cloud c;
    for (const auto& q : grid) c.points.push_back(q.cast<float>());
    MetricInput in;
    in.pred = &c, in.mesh = &m, in.seed = 3;
    const MetricInfo* info = Registry::get().metric("nuc");
    ASSERT_NE(info, nullptr);
    const auto direct =
        info->compute(in, resolve_params(info->params, {{"p", 0.004}, {"disks", 500}}, "t"));
    EXPECT_DOUBLE_EQ(v, direct.at("nuc@0.004"));
    fails({"nuc", "--pred", pred}, {"mesh"});
}

TEST_F(EvalCli, MissingInputsGiveClearErrors) {
    const std::string p = points("p.xyz", {{0, 0, 0}, {1, 0, 0}});
    const std::string g = points("g.xyz", {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}});
    fails({"chamfer_l1_avg", "--pred", p}, {"chamfer_l1_avg", "ground-truth"});
    const std::string I = matrix("id.txt", Eigen::Matrix4d::Identity());
    fails({"transform_error", "--t-gt", I}, {"transform_error", "T_est"});
    fails({"transform_error", "--t-est", I}, {"transform_error", "T_gt"});
    fails({"emd", "--pred", p, "--gt", g}, {"emd", "resample"});
    const std::string no_faces = write_file("nofaces.off", "OFF\n3 0 0\n0 0 0\n1 0 0\n0 1 0\n");
    fails({"deviation", "--pred", p, "--mesh", no_faces}, {no_faces, "no faces"});
    fails({"transform_error", "--t-est", path("missing.txt"), "--t-gt", I}, {"missing.txt"}, 1);
}

// ---------------------------------------------------------------------------------------------

using PoseIo = test::TempDirTest;

TEST_F(PoseIo, WriteReadRoundTripIsExact) {
    Pose T = Pose::Identity();
    T.linear() = (rot(37.123, Vec3d(0.3, -1, 2)) * rot(-170, Vec3d(1, 0.2, 0))).eval();
    T.translation() = Vec3d(1e-7 / 3, -12345.678901234567, 2.0 / 3);
    write_pose_matrix(path("t.txt"), T);
    const Pose back = read_pose_matrix(path("t.txt"));
    EXPECT_EQ(back.matrix(), T.matrix());  // 17 significant digits round-trip doubles
    const std::string text = read_bytes(path("t.txt"));
    EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 4) << text;
}

TEST_F(PoseIo, CommentsCommasAndOneLineAreAccepted) {
    const Pose T = read_pose_matrix(write_file(
        "t.txt", "# T_target_source\n0,-1,0, 1.5 # row 0\n1 0 0 -2\n\n0 0 1 3e-1\n0 0 0 1"));
    Eigen::Matrix4d want;
    want << 0, -1, 0, 1.5, 1, 0, 0, -2, 0, 0, 1, 0.3, 0, 0, 0, 1;
    EXPECT_EQ(T.matrix(), want);
    EXPECT_EQ(read_pose_matrix(write_file("one.txt", "1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\n")).matrix(),
              Eigen::Matrix4d::Identity());
}

TEST_F(PoseIo, ErrorsNameTheFileAndLine) {
    auto message = [&](const std::string& name, const std::string& text) -> std::string {
        const std::string p = write_file(name, text);
        try {
            read_pose_matrix(p);
        } catch (const Error& e) {
            EXPECT_TRUE(has(e.what(), p)) << e.what();
            return e.what();
        }
        ADD_FAILURE() << name << " was accepted";
        return "";
    };
    const std::string rows = "1 0 0 0\n0 1 0 0\n0 0 1 0\n";
    EXPECT_TRUE(has(message("15.txt", rows + "0 0 0\n"), "found 15"));
    EXPECT_TRUE(has(message("17.txt", rows + "0 0 0 1 7\n"), "found 17"));
    EXPECT_TRUE(has(message("empty.txt", ""), "found 0"));
    const std::string word = message("word.txt", "1 0 0 0\n\n0 1 x 0\n0 0 1 0\n0 0 0 1\n");
    EXPECT_TRUE(has(word, "line 3") && has(word, "'x'")) << word;
    EXPECT_TRUE(has(message("glued.txt", "1 0 0 0\n0 1 0 0\n0 0 1 0q\n0 0 0 1\n"), "line 3"));
    EXPECT_TRUE(has(message("nan.txt", "1 0 0 0\n0 1 0 0\n0 0 1 nan\n0 0 0 1\n"), "line 3"));
    EXPECT_TRUE(has(message("inf.txt", "1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 inf\n"), "line 4"));
    EXPECT_TRUE(has(message("last.txt", rows + "0 0 0 2\n"), "last row"));
    EXPECT_TRUE(has(message("scale.txt", "1.01 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n"), "rotation"));
    EXPECT_TRUE(has(message("mirror.txt", "1 0 0 0\n0 1 0 0\n0 0 -1 0\n0 0 0 1\n"), "rotation"));
    EXPECT_TRUE(has(message("shear.txt", "1 0.1 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n"), "rotation"));
    EXPECT_THROW(read_pose_matrix(path("does_not_exist.txt")), Error);
    // A rotation printed to 6 decimals (|R^T R - I| ~ 1e-6) is within the 1e-4 tolerance.
    const Eigen::Matrix3d R = rot(33, Vec3d(1, 2, 3));
    char buf[512];
    std::snprintf(buf, sizeof buf,
                  "%.6f %.6f %.6f 1\n%.6f %.6f %.6f 2\n%.6f %.6f %.6f 3\n0 0 0 1\n", R(0, 0),
                  R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0), R(2, 1), R(2, 2));
    EXPECT_NEAR((read_pose_matrix(write_file("six.txt", buf)).linear() - R).norm(), 0, 1e-5);
}

}  // namespace
}  // namespace pcb
