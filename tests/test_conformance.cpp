// Conformance over the registry: every method, metric and dataset generator registered runs on a
// tiny input with its default parameters, returns a well-formed result, and gives the same result
// twice for the same seed. Dataset loaders (DatasetInfo::loader) run on small fixtures written in
// their layouts instead, and must give the same clouds whatever the seed.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <functional>
#include <map>

#include "core/error.hpp"
#include "core/io.hpp"
#include "core/random.hpp"
#include "core/registry.hpp"
#include "learned_models.hpp"
#include "test_util.hpp"

namespace pcb {
namespace {

// 400 points on two planes with normals, colours and intensity, so every optional field is
// exercised (scale ~ 0.2 m, so default leaf and radius parameters see several points).
Cloud tiny_cloud(bool all_fields) {
    std::mt19937_64 rng(11);
    Cloud c;
    for (int i = 0; i < 400; ++i) {
        const bool wall = i % 2;
        const float a = static_cast<float>(uniform01(rng) * 0.2),
                    b = static_cast<float>(uniform01(rng) * 0.2);
        c.points.push_back(wall ? Vec3f(a, 0.f, b) : Vec3f(a, b, 0.f));
        if (!all_fields) continue;
        c.normals.push_back(wall ? Vec3f(0, 1, 0) : Vec3f(0, 0, 1));
        c.colors.push_back(
            Rgb8{static_cast<uint8_t>(i % 256), static_cast<uint8_t>(wall ? 200 : 20), 7});
        c.intensity.push_back(static_cast<float>(i) / 400.f);
    }
    return c;
}

bool same(const Cloud& a, const Cloud& b) {
    return a.points == b.points && a.normals == b.normals && a.colors == b.colors &&
           a.intensity == b.intensity;
}

Params defaults(const std::vector<ParamSpec>& specs) {
    return resolve_params(specs, json::object(), "defaults");
}

// The external methods (methods/external/) have no default command: here they run the test
// scripts of tests/data/external/ (pure python3), every other parameter at its default. The
// scripts are deterministic in {seed}; the filter's keeps every field (ASCII PLY in and out).
// The learned methods (methods/learned/) run a tiny model of tests/learned/make_tiny_models.py
// (usip and usip_desc too: their default models are trained separately); torchscript_upsampler
// the tiny up_half, the learned upsamplers (pu_net, mpu, pu_gan, gpu_gan) their committed models.
json conformance_given(const std::string& method) {
    const std::string py = test::py_prefix();
    if (method == "torchscript_detector" || method == "usip")
        return {{"model", test::tiny_model("det_shift")}};
    if (method == "torchscript_descriptor" || method == "usip_desc")
        return {{"model", test::tiny_model("desc_known")}};
    if (method == "torchscript_upsampler") return {{"model", test::tiny_model("up_half")}};
    static const std::map<std::string, json> given = {
        {"external_filter",
         {{"command", py + "every_second.py {input} {output}"}, {"output_format", "ply"}}},
        {"external_upsampler",
         {{"command", py + "upsample_jitter.py {input} {output} {ratio} {seed}"}}},
        {"external_detector", {{"command", py + "top_z.py {input} {output} indices 40"}}},
        {"external_descriptor",
         {{"command", py + "centroid_descriptor.py {input} {keypoints} {output}"}}},
    };
    const auto it = given.find(method);
    return it == given.end() ? json::object() : it->second;
}

Params defaults(const MethodInfo& info) {
    return resolve_params(info.params, conformance_given(info.name), "defaults");
}

Context ctx_with(int threads) { return Context{123, threads}; }

void check_cloud_stage(const MethodInfo& info, const Cloud& in) {
    Context c1 = ctx_with(1), c2 = ctx_with(2);
    const Cloud a = info.make_cloud_stage(defaults(info))->apply(in, c1);
    const Cloud b = info.make_cloud_stage(defaults(info))->apply(in, c2);
    EXPECT_NO_THROW(a.check(info.name));
    EXPECT_TRUE(same(a, b)) << "two runs with the same seed differ";
    for (const auto& p : a.points) ASSERT_TRUE(p.allFinite());
    if (info.kind() == StageKind::filter && !a.empty()) {  // filters keep the fields
        // (a normal estimator adds normals: the one filter that makes a field)
        EXPECT_EQ(a.has_normals(),
                  in.has_normals() || info.name == "normals_pcl" || info.name == "normals");
        EXPECT_EQ(a.has_colors(), in.has_colors());
        EXPECT_EQ(a.has_intensity(), in.has_intensity());
    }
}

void check_detector(const MethodInfo& info, const Cloud& in) {
    Context c1 = ctx_with(1), c2 = ctx_with(2);
    const Keypoints a = info.make_detector(defaults(info))->detect(in, c1);
    const Keypoints b = info.make_detector(defaults(info))->detect(in, c2);
    EXPECT_EQ(a.points, b.points) << "two runs with the same seed differ";
    EXPECT_EQ(a.source_index, b.source_index);
    EXPECT_EQ(a.response, b.response);
    ASSERT_EQ(a.source_index.size(), a.size());
    ASSERT_EQ(a.response.size(), a.size()) << "every detection needs a response (fixed count)";
    for (size_t i = 0; i < a.size(); ++i) {
        ASSERT_TRUE(a.points[i].allFinite());
        const int64_t s = a.source_index[i];
        ASSERT_GE(s, -1);
        ASSERT_LT(s, static_cast<int64_t>(in.size()));
        if (s >= 0) {
            EXPECT_EQ(a.points[i], in.points[static_cast<size_t>(s)]);
        }
    }
}

Keypoints every_nth_point(const Cloud& c, size_t n) {
    Keypoints k;
    for (size_t i = 0; i < c.size(); i += n) {
        k.points.push_back(c.points[i]);
        k.source_index.push_back(static_cast<int64_t>(i));
        k.response.push_back(1.f);
    }
    return k;
}

bool same_bits(const Features& a, const Features& b) {
    return a.dim == b.dim && a.data.size() == b.data.size() &&
           std::memcmp(a.data.data(), b.data.data(), a.data.size() * sizeof(float)) == 0;
}

void check_descriptor(const MethodInfo& info, const Cloud& in) {
    const Keypoints kp = every_nth_point(in, 20);
    Context c1 = ctx_with(1), c2 = ctx_with(2);
    Features a, b;
    try {
        a = info.make_descriptor(defaults(info))->describe(in, kp, c1);
    } catch (const Error& e) {  // a colour descriptor may refuse a cloud without colours
        const std::string what = e.what();
        EXPECT_TRUE(!in.has_colors() && what.find("colour") != std::string::npos) << what;
        return;
    }
    b = info.make_descriptor(defaults(info))->describe(in, kp, c2);
    EXPECT_GT(a.dim, 0);
    EXPECT_EQ(a.size(), kp.size()) << "one row per keypoint";
    EXPECT_TRUE(same_bits(a, b)) << "two runs with the same seed differ";
}

// 600 points on three orthogonal planes (a corner: a rigid motion is determined by the points,
// which ICP needs), 0.2 m a side.
Cloud corner_cloud() {
    std::mt19937_64 rng(12);
    Cloud c;
    for (int i = 0; i < 600; ++i) {
        const float a = static_cast<float>(uniform01(rng) * 0.2),
                    b = static_cast<float>(uniform01(rng) * 0.2);
        c.points.push_back(i % 3 == 0 ? Vec3f(a, b, 0.f)
                                      : (i % 3 == 1 ? Vec3f(a, 0.f, b) : Vec3f(0.f, a, b)));
    }
    return c;
}

// View B is view A moved by a small known motion; every 10th point is a keypoint with the same
// made-up feature in both views (distinct rows), so every match is correct and exact. Every
// aligner must recover the motion (to 0.1 mm and 0.01 deg: float coordinates), report it the same
// at 1 and 2 threads, and say it converged.
void check_aligner(const MethodInfo& info) {
    const Cloud in = corner_cloud();
    const Pose T_ab = Eigen::Translation3d(0.01, -0.005, 0.002) *
                      Eigen::AngleAxisd(0.05, Vec3d(0.3, 0.2, 1.0).normalized());
    Cloud b = in;
    for (auto& p : b.points) p = (T_ab.inverse() * p.cast<double>()).cast<float>();
    const Keypoints ka = every_nth_point(in, 10), kb = every_nth_point(b, 10);
    Features f{"made_up", 4, {}};
    for (size_t i = 0; i < ka.size(); ++i)
        for (int j = 0; j < 4; ++j) f.data.push_back(static_cast<float>((i * 7919 + j * 31) % 97));
    const View target{&in, &ka, &f}, source{&b, &kb, &f};
    Context c1 = ctx_with(1), c2 = ctx_with(2);
    const Alignment x =
        info.make_aligner(defaults(info))->align(source, target, Pose::Identity(), c1);
    const Alignment y =
        info.make_aligner(defaults(info))->align(source, target, Pose::Identity(), c2);
    ASSERT_TRUE(x.T_target_source.matrix().allFinite());
    const double rte_m = (x.T_target_source.translation() - T_ab.translation()).norm();
    const double rre_deg =
        Eigen::AngleAxisd(T_ab.rotation().transpose() * x.T_target_source.rotation()).angle() *
        180.0 / M_PI;
    EXPECT_LT(rte_m, 1e-4) << "recovered translation off by " << rte_m << " m";
    EXPECT_LT(rre_deg, 1e-2) << "recovered rotation off by " << rre_deg << " deg";
    EXPECT_TRUE(x.converged);
    EXPECT_TRUE(x.T_target_source.isApprox(y.T_target_source, 0.0))
        << "two runs with the same seed differ";
    EXPECT_EQ(x.ransac_iterations, y.ransac_iterations);
    EXPECT_EQ(x.inliers, y.inliers);
}

// A method's file lives in the folder of its kind (methods/filters/, methods/detectors/, ...),
// or in the folder of what it wraps when that serves several kinds (methods/external/,
// methods/learned/); methods
// the tests register for themselves live in tests/.
TEST(Conformance, EveryMethodLivesInTheFolderOfItsKind) {
    for (const auto& [name, info] : Registry::get().methods()) {
        const std::string& src = info.source;
        const bool in_kind =
            src.find(std::string("/methods/") + plural(info.kind()) + "/") != std::string::npos;
        const bool multi_kind = src.find("/methods/external/") != std::string::npos ||
                                src.find("/methods/learned/") != std::string::npos;
        const bool test_only = src.find("/tests/") != std::string::npos;
        EXPECT_TRUE(in_kind || multi_kind || test_only)
            << name << " (" << to_string(info.kind()) << ") is registered in " << src;
    }
}

TEST(Conformance, EveryMethodRunsAndIsDeterministic) {
    ASSERT_FALSE(Registry::get().methods().empty());
    for (const auto& [name, info] : Registry::get().methods()) {
        SCOPED_TRACE(name);
        EXPECT_FALSE(info.doc.empty());
        for (const auto& p : info.params) {
            EXPECT_FALSE(p.doc.empty()) << p.name;
            if (is_wildcard(p)) continue;  // extra_params: no default (absent unless given)
            json v = p.default_value;
            EXPECT_EQ(p.check(v), "") << "default of " << p.name << " violates its own constraint";
        }
        for (bool fields : {false, true}) {
            const Cloud in = tiny_cloud(fields);
            switch (info.kind()) {
                case StageKind::filter:
                case StageKind::upsampler:
                    check_cloud_stage(info, in);
                    break;
                case StageKind::detector:
                    check_detector(info, in);
                    break;
                case StageKind::descriptor:
                    check_descriptor(info, in);
                    break;
                case StageKind::aligner:
                    if (!fields) check_aligner(info);  // on its own cloud (a corner)
                    break;
            }
        }
    }
}

// An empty cloud reaching a filter (a pass-through that kept nothing, say) is an error that
// names the method, not a silently empty run. `identity` alone passes it on unchanged.
TEST(Conformance, EveryCloudStageDetectorAndDescriptorRefusesAnEmptyCloudByName) {
    for (const auto& [name, info] : Registry::get().methods()) {
        if (info.kind() == StageKind::aligner || name == "identity") continue;
        SCOPED_TRACE(name);
        Context ctx{5, 1};
        try {
            const Params p = defaults(info);
            if (info.is_cloud_stage()) info.make_cloud_stage(p)->apply(Cloud{}, ctx);
            if (info.kind() == StageKind::detector) info.make_detector(p)->detect(Cloud{}, ctx);
            if (info.kind() == StageKind::descriptor)
                info.make_descriptor(p)->describe(Cloud{}, Keypoints{}, ctx);
            ADD_FAILURE() << name << " accepted an empty cloud";
        } catch (const Error& e) {
            EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
            EXPECT_NE(std::string(e.what()).find("empty"), std::string::npos) << e.what();
        }
    }
}
TEST(Conformance, EveryMetricReportsItsRegisteredOutputs) {
    const Cloud pred = tiny_cloud(true), gt = tiny_cloud(false);
    Mesh mesh;
    mesh.vertices = {Vec3f(0, 0, 0), Vec3f(0.2f, 0, 0), Vec3f(0.2f, 0.2f, 0), Vec3f(0, 0.2f, 0)};
    mesh.triangles = {{0, 1, 2}, {0, 2, 3}};
    // Every input a metric may need: poses, keypoints of two views, view B's cloud.
    Pose t_gt = Pose::Identity(), t_est = Pose::Identity();
    t_gt.translate(Vec3d(0.01, 0, 0));
    t_est.rotate(Eigen::AngleAxisd(0.02, Vec3d::UnitZ()));
    Keypoints kp_a, kp_b;
    for (size_t i = 0; i < 20; ++i) {
        kp_a.points.push_back(pred.points[i * 3]);
        kp_b.points.push_back(gt.points[i * 5]);
        kp_a.source_index.push_back(static_cast<int64_t>(i * 3));
        kp_b.source_index.push_back(static_cast<int64_t>(i * 5));
        kp_a.response.push_back(1.f), kp_b.response.push_back(1.f);
    }
    Alignment alignment;
    alignment.T_target_source = t_est;
    alignment.ransac_iterations = 42, alignment.inliers = 12, alignment.correspondences = 20;
    for (const auto& [name, info] : Registry::get().metrics()) {
        SCOPED_TRACE(name);
        ASSERT_FALSE(info.outputs.empty());
        MetricInput in;
        in.pred = &pred, in.input = &pred, in.gt = &gt, in.mesh = &mesh;
        in.T_est = &t_est, in.T_gt = &t_gt, in.source = &gt;
        in.kp_a = &kp_a, in.kp_b = &kp_b, in.T_ab = &t_gt, in.cloud_b = &gt;
        in.alignment = &alignment;
        in.stage_time_s = {{"filter", 0.5}};
        in.seed = 5;
        const auto a = info.compute(in, defaults(info.params));
        const auto b = info.compute(in, defaults(info.params));
        ASSERT_FALSE(a.empty());
        for (const auto& [value, number] : a) {
            const MetricOutput* out = Registry::get().output_for(value);
            ASSERT_NE(out, nullptr) << value << " is not a registered output";
            EXPECT_TRUE(std::isfinite(number)) << value;
            if (!out->timing) {
                EXPECT_EQ(number, b.at(value)) << value;
            }
        }
    }
}

// --- Loaders run on fixtures written in their public layouts (tests/test_loaders.cpp checks
// the values; here every registered loader must load its fixture as well-formed items). A loader
// registered without an entry in loader_fixtures() fails the suite.

using LoaderFixture = std::function<std::vector<json>(const std::string& dir)>;

void put_text(const std::string& path, const std::string& text) {
    std::filesystem::create_directories(std::filesystem::path(path).parent_path());
    test::write_text(path, text);
}

Cloud small_cloud(int salt) {
    Cloud c = tiny_cloud(false);
    c.points.resize(60);
    for (auto& p : c.points) p += Vec3f(0.01f * static_cast<float>(salt), 0, 0);
    return c;
}

const char* kBoxOff =
    "OFF\n8 6 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n0 0 1\n1 0 1\n1 1 1\n0 1 1\n"
    "4 0 1 2 3\n4 4 7 6 5\n4 0 4 5 1\n4 1 5 6 2\n4 2 6 7 3\n4 3 7 4 0\n";
const char* kGluedBoxOff =
    "OFF8 6 0\n0 0 0\n2 0 0\n2 2 0\n0 2 0\n0 0 2\n2 0 2\n2 2 2\n0 2 2\n"
    "4 0 1 2 3\n4 4 7 6 5\n4 0 4 5 1\n4 1 5 6 2\n4 2 6 7 3\n4 3 7 4 0\n";
const char* kPoseLine = "1 0 0 0.5 0 1 0 0 0 0 1 0\n";
const char* kPose4x4 = "1 0 0 0.5\n0 1 0 0\n0 0 1 0\n0 0 0 1\n";

const std::map<std::string, LoaderFixture>& loader_fixtures() {
    static const std::map<std::string, LoaderFixture> fixtures = {
        {"kitti_odometry",
         [](const std::string& dir) {
             const std::string seq = dir + "/sequences/00";
             std::filesystem::create_directories(seq + "/velodyne");
             std::string poses;
             for (int k = 0; k < 3; ++k) {
                 Cloud c = small_cloud(k);
                 c.intensity.assign(c.size(), 0.25f);
                 write_kitti_bin(seq + "/velodyne/00000" + std::to_string(k) + ".bin", c);
                 poses += kPoseLine;
             }
             put_text(seq + "/calib.txt", "Tr: 0 -1 0 0 0 0 -1 0 1 0 0 0.2\n");
             put_text(dir + "/poses/00.txt", poses);
             return std::vector<json>{{{"root", dir}}, {{"root", dir}, {"step", 2}}};
         }},
        {"fragments_3dmatch",
         [](const std::string& dir) {
             for (int k = 0; k < 3; ++k)
                 write_cloud(dir + "/cloud_bin_" + std::to_string(k) + ".ply", small_cloud(k));
             put_text(dir + "/gt.log", std::string("0 1 3\n") + kPose4x4 + "1 2 3\n" + kPose4x4);
             return std::vector<json>{{{"root", dir}}};
         }},
        {"modelnet40",
         [](const std::string& dir) {
             put_text(dir + "/chair/test/chair_0001.off", kBoxOff);
             put_text(dir + "/chair/test/chair_0002.off", kGluedBoxOff);
             put_text(dir + "/desk/test/desk_0001.off", kGluedBoxOff);
             const json base = {{"root", dir}, {"points", 200}};
             json pairs = base;
             pairs["pairs"] = true;
             return std::vector<json>{base, pairs};
         }},
        {"pu_folder",
         [](const std::string& dir) {
             for (const std::string stem : {"camel", "cow"}) {
                 write_cloud(dir + "/input/" + stem + ".xyz", small_cloud(1));
                 write_cloud(dir + "/gt/" + stem + ".xyz", small_cloud(2));
                 put_text(dir + "/meshes/" + stem + ".off", kBoxOff);
             }
             return std::vector<json>{{{"input_dir", dir + "/input"}},
                                      {{"input_dir", dir + "/input"},
                                       {"gt_dir", dir + "/gt"},
                                       {"mesh_dir", dir + "/meshes"}}};
         }},
        {"cloud_folder",
         [](const std::string& dir) {
             write_cloud(dir + "/a.ply", small_cloud(0));
             write_cloud(dir + "/b.pcd", small_cloud(1));
             write_cloud(dir + "/c.xyz", small_cloud(2));
             put_text(dir + "/poses.txt", std::string(kPoseLine) + kPoseLine + kPoseLine);
             return std::vector<json>{{{"root", dir}}, {{"root", dir}, {"poses", "poses.txt"}}};
         }},
    };
    return fixtures;
}

void check_pair(const DatasetItem& item, const std::string& name) {
    if (!item.is_pair() && !item.T_ab) return;
    ASSERT_TRUE(item.input_b) << item.id << ": T_ab without input_b";
    ASSERT_TRUE(item.T_ab.has_value()) << item.id << ": input_b without T_ab";
    EXPECT_FALSE(item.input_b->empty()) << item.id;
    EXPECT_NO_THROW(item.input_b->check(name));
    for (const auto& p : item.input_b->points) ASSERT_TRUE(p.allFinite()) << item.id;
    EXPECT_TRUE(item.T_ab->matrix().allFinite()) << item.id;
}

void check_loader(const std::string& name, const DatasetInfo& info) {
    const auto fixture = loader_fixtures().find(name);
    ASSERT_TRUE(fixture != loader_fixtures().end())
        << "loader " << name << " has no fixture: add one to loader_fixtures()";
    EXPECT_FALSE(info.doc.empty());
    for (const auto& spec : info.params) EXPECT_FALSE(spec.doc.empty()) << spec.name;
    const test::TempDir dir;
    for (const json& given : fixture->second(dir.path)) {
        SCOPED_TRACE(given.dump());
        const Params p = resolve_params(info.params, given, name);
        const auto items = info.items(p);
        ASSERT_FALSE(items.empty());
        EXPECT_EQ(info.items(p), items);
        std::vector<Pose> poses;
        for (size_t k = 0; k < items.size(); ++k) {
            const DatasetItem a = info.make(p, items[k], 1), b = info.make(p, items[k], 2);
            EXPECT_EQ(a.id, items[k]);
            EXPECT_FALSE(a.input.empty()) << items[k];
            EXPECT_NO_THROW(a.input.check(name));
            EXPECT_NO_THROW(a.gt.check(name));
            for (const auto& q : a.input.points) ASSERT_TRUE(q.allFinite()) << items[k];
            // Loaders ignore the seed: same params, same clouds.
            EXPECT_TRUE(same(a.input, b.input)) << items[k];
            EXPECT_TRUE(same(a.gt, b.gt)) << items[k];
            EXPECT_EQ(a.is_pair(), b.is_pair());
            if (a.is_pair() && b.is_pair()) {
                EXPECT_TRUE(same(*a.input_b, *b.input_b)) << items[k];
                EXPECT_EQ(a.T_ab->matrix(), b.T_ab->matrix());
            }
            check_pair(a, name);
            if (a.pose) {
                if (poses.empty()) poses = info.poses(p);
                ASSERT_EQ(poses.size(), items.size());
                EXPECT_EQ(a.pose->matrix(), poses[k].matrix()) << items[k];
            }
        }
    }
}

TEST(Conformance, EveryDatasetGeneratorIsSeeded) {
    for (const auto& [name, info] : Registry::get().datasets()) {
        SCOPED_TRACE(name);
        if (info.is_loader()) {
            check_loader(name, info);
            continue;
        }
        const Params p = defaults(info.params);
        const auto items = info.items(p);
        ASSERT_FALSE(items.empty());
        const DatasetItem a = info.make(p, items[0], 1), b = info.make(p, items[0], 1),
                          c = info.make(p, items[0], 2);
        EXPECT_FALSE(a.input.empty());
        EXPECT_NO_THROW(a.input.check(name));
        EXPECT_TRUE(same(a.input, b.input)) << "same seed, different clouds";
        EXPECT_TRUE(same(a.gt, b.gt));
        EXPECT_FALSE(same(a.input, c.input)) << "the seed is not used";
        check_pair(a, name);
        if (a.is_pair() && b.is_pair()) {
            EXPECT_TRUE(same(*a.input_b, *b.input_b)) << "same seed, different B";
            EXPECT_EQ(a.T_ab->matrix(), b.T_ab->matrix());
        }
    }
}

TEST(Conformance, EveryLoaderFixtureNamesARegisteredLoader) {
    for (const auto& [name, fixture] : loader_fixtures()) {
        const DatasetInfo* info = Registry::get().dataset(name);
        ASSERT_NE(info, nullptr) << name << " has a fixture but is not registered";
        EXPECT_TRUE(info->is_loader()) << name;
    }
}

}  // namespace
}  // namespace pcb
