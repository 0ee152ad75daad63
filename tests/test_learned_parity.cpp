// Python-vs-C++ parity of TorchScript models (docs/learned.md): the same inputs (the harness's own
// preprocessing of a cloud) through pcbench's runtime and through torch in Python
// (tests/learned/parity.py) give outputs within 1e-5. Runs on the tiny models of
// tests/learned/make_tiny_models.py and on every committed model, each on 16384 points of a
// real capture (tests/data/real/kinect_frame0.pcd, a Kinect frame in metres), the upsamplers on
// normalised patches of it.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>

#include "core/fs.hpp"
#include "core/io.hpp"
#include "core/knn.hpp"
#include "core/params.hpp"
#include "core/random.hpp"
#include "learned_models.hpp"
#include "methods/learned/learned_input.hpp"
#include "methods/learned/torchscript_runtime.hpp"
#include "test_util.hpp"

namespace pcb {
namespace {

namespace fs = std::filesystem;

void write_floats(const std::string& path, const std::vector<float>& v) {
    std::ofstream(path, std::ios::binary)
        .write(reinterpret_cast<const char*>(v.data()), std::streamsize(v.size() * sizeof(float)));
}

std::vector<float> read_floats(const std::string& path) {
    const std::string bytes = read_file(path);
    std::vector<float> v(bytes.size() / sizeof(float));
    std::memcpy(v.data(), bytes.data(), v.size() * sizeof(float));
    return v;
}

float max_abs_diff(const std::vector<float>& a, const std::vector<float>& b) {
    EXPECT_EQ(a.size(), b.size());
    float worst = 0.f;
    for (size_t i = 0; i < a.size() && i < b.size(); ++i)
        worst = std::max(worst, std::abs(a[i] - b[i]));
    return worst;
}

// Two noisy perpendicular 20 m planes (a street-like scale for USIP's normal radius).
std::vector<Vec3f> planes(size_t n, uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::vector<Vec3f> pts;
    for (size_t i = 0; i < n; ++i) {
        const auto a = static_cast<float>(uniform01(rng) * 20),
                   b = static_cast<float>(uniform01(rng) * 20);
        const auto e = static_cast<float>(0.02 * normal01(rng));
        pts.push_back(i % 2 ? Vec3f(a, e, b) : Vec3f(a, b, e));
    }
    return pts;
}

// 20000 seeded random finite points of a real Kinect frame (the whole 300k-point frame would
// make the street-sized normal radius of the committed models cost minutes).
std::vector<Vec3f> real_scan() {
    ReadOptions drop;
    drop.non_finite = NonFinitePolicy::drop;
    const Cloud c = read_cloud(std::string(PCB_TEST_DATA_DIR) + "/real/kinect_frame0.pcd", drop);
    std::mt19937_64 rng(5);
    std::vector<Vec3f> pts;
    for (const size_t i : random_subset_indices(c.size(), 20000, rng)) pts.push_back(c.points[i]);
    return pts;
}

// Runs `model` (a detector or descriptor) on the harness's inputs from `cloud` (n of its points)
// in C++ and in Python.
void check_parity(const std::string& model, learned::ModelKind kind,
                  const std::vector<Vec3f>& cloud, size_t n) {
    SCOPED_TRACE(model);
    const auto net = learned::load_model(model, kind, "parity");
    const learned::ModelMeta& meta = net->meta();
    std::mt19937_64 rng(3);
    const learned::ModelPoints mp =
        learned::model_points(cloud, n, meta.features, meta.preprocess.normal_radius_m, 2, rng);
    ASSERT_EQ(mp.xyz.size(), n);
    const bool detector = kind == learned::ModelKind::detector;
    std::vector<Vec3f> third;  // nodes or keypoints
    if (detector) {
        for (const size_t i : learned::sample_nodes(mp.xyz, size_t(meta.preprocess.nodes),
                                                    meta.preprocess.node_subset, rng))
            third.push_back(mp.xyz[i]);
    } else {
        for (size_t i = 0; i < mp.xyz.size(); i += 50) third.push_back(mp.xyz[i]);
    }
    const std::vector<float> xyz = learned::flat(mp.xyz), nodes = learned::flat(third);
    test::TempDir dir;
    write_floats(dir.file("xyz.bin"), xyz);
    write_floats(dir.file("feat.bin"), mp.features);
    write_floats(dir.file("third.bin"), nodes);
    const auto n = int64_t(mp.xyz.size()), f = int64_t(meta.features.size()),
               m = int64_t(third.size());
    test::write_text(dir.file("shapes.json"),
                     json::array({json::array({"xyz", {1, n, 3}}), json::array({"feat", {1, n, f}}),
                                  json::array({"third", {1, m, 3}})})
                         .dump());
    const test::CommandResult r = test::run_command(
        {"/usr/bin/python3", std::string(PCB_SOURCE_DIR) + "/tests/learned/parity.py", net->path(),
         dir.path});
    ASSERT_EQ(r.status, 0) << r.err
                           << "\n(parity.py needs /usr/bin/python3 with torch: run "
                              "scripts/setup)";
    if (detector) {
        const learned::DetectorOutput out = net->detect(xyz, mp.features, nodes);
        EXPECT_LT(max_abs_diff(out.kp, read_floats(dir.file("out0.bin"))), 1e-5f);
        EXPECT_LT(max_abs_diff(out.score, read_floats(dir.file("out1.bin"))), 1e-5f);
    } else {
        const std::vector<float> desc = net->describe(xyz, mp.features, nodes);
        EXPECT_LT(max_abs_diff(desc, read_floats(dir.file("out0.bin"))), 1e-5f);
    }
}

// Runs upsampler `model` on 4 patches of `cloud` (the model's P nearest points of 4 random
// points, each normalised to the unit sphere as the adapter does) in C++ and in Python.
void check_upsampler_parity(const std::string& model, const std::vector<Vec3f>& cloud) {
    SCOPED_TRACE(model);
    const auto net = learned::load_model(model, learned::ModelKind::upsampler, "parity");
    const auto p = size_t(net->meta().preprocess.points);
    const KdTree tree(cloud);
    std::mt19937_64 rng(8);
    std::vector<float> flat;
    for (int b = 0; b < 4; ++b) {
        const std::vector<size_t> near = tree.knn(cloud[uniform_index(rng, cloud.size())], p);
        Vec3d c = Vec3d::Zero();
        for (const size_t i : near) c += cloud[i].cast<double>() / double(p);
        double far = 0.0;
        for (const size_t i : near) far = std::max(far, (cloud[i].cast<double>() - c).norm());
        for (const size_t i : near)
            for (int d = 0; d < 3; ++d) flat.push_back(float((cloud[i][d] - c[d]) / far));
    }
    test::TempDir dir;
    write_floats(dir.file("patch.bin"), flat);
    test::write_text(dir.file("shapes.json"),
                     json::array({json::array({"patch", {4, int64_t(p), 3}})}).dump());
    const test::CommandResult r = test::run_command(
        {"/usr/bin/python3", std::string(PCB_SOURCE_DIR) + "/tests/learned/parity.py", net->path(),
         dir.path});
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_LT(max_abs_diff(net->upsample(flat, 4, int64_t(p)), read_floats(dir.file("out0.bin"))),
              1e-5f);
}

TEST(LearnedParity, RuntimeAndPythonAgreeToOneE5) {
    const std::vector<Vec3f> street = planes(20000, 4);
    check_parity(test::tiny_model("det_wide"), learned::ModelKind::detector, street, 8192);
    check_parity(test::tiny_model("desc_known"), learned::ModelKind::descriptor, street, 8192);
    // Every committed model, on 16384 points of a real capture.
    const std::vector<Vec3f> real = real_scan();
    ASSERT_GT(real.size(), 16384u);
    for (const auto& [file, kind] :
         {std::pair{"usip/usip.pt", learned::ModelKind::detector},
          std::pair{"usip_desc/usip_desc.pt", learned::ModelKind::descriptor},
          std::pair{"usip_desc_rs/usip_desc_rs.pt", learned::ModelKind::descriptor},
          std::pair{"usip_lambda_0.01/usip.pt", learned::ModelKind::detector},
          std::pair{"usip_lambda_0.1/usip.pt", learned::ModelKind::detector},
          std::pair{"usip_lambda_1/usip.pt", learned::ModelKind::detector},
          std::pair{"usip_lambda_10/usip.pt", learned::ModelKind::detector},
          std::pair{"usip_room/usip.pt", learned::ModelKind::detector},
          std::pair{"usip_objects/usip.pt", learned::ModelKind::detector}}) {
        const fs::path p = fs::path(repository_root()) / "models" / file;
        ASSERT_TRUE(fs::exists(p)) << p << " is a committed model";
        check_parity(p.string(), kind, real, 16384);
    }
    for (const char* file :
         {"pu_net/pu_net.pt", "mpu/mpu.pt", "pu_gan/pu_gan.pt", "gpu_gan/gpu_gan.pt"}) {
        const fs::path p = fs::path(repository_root()) / "models" / file;
        ASSERT_TRUE(fs::exists(p)) << p << " is a committed model";
        check_upsampler_parity(p.string(), real);
    }
}

}  // namespace
}  // namespace pcb
