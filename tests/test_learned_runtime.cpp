// The TorchScript runtime and the learned adapters (methods/learned/, docs/learned.md) on tiny
// models made by tests/learned/make_tiny_models.py: metadata checks, error paths (as pcb::Error
// naming the file and field, and through the harness as failed runs), the harness's
// preprocessing (the model's inputs re-derived here), selection, seeding, threads, model paths.
#include <dlfcn.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <numeric>
#include <optional>
#include <random>
#include <set>

#include "core/error.hpp"
#include "core/fs.hpp"
#include "core/model_path.hpp"
#include "core/omp_scope.hpp"
#include "core/random.hpp"
#include "core/registry.hpp"
#include "harness/manifest.hpp"
#include "harness/runner.hpp"
#include "harness/store.hpp"
#include "kernels/normals/normals_kernel.hpp"
#include "learned_models.hpp"
#include "methods/learned/learned_input.hpp"
#include "methods/learned/torchscript_runtime.hpp"
#include "metrics/keypoint_select.hpp"
#include "test_util.hpp"

namespace pcb {
namespace {

namespace fs = std::filesystem;
using learned::ModelKind;
using test::tiny_model;

int omp_max_threads() {
    const auto get = reinterpret_cast<int (*)()>(dlsym(RTLD_DEFAULT, "omp_get_max_threads"));
    return get ? get() : -1;
}

// `points` points on two perpendicular 1 m planes (z = 0 and y = 0) with some noise.
Cloud planes(size_t points, uint64_t seed) {
    std::mt19937_64 rng(seed);
    Cloud c;
    for (size_t i = 0; i < points; ++i) {
        const auto a = static_cast<float>(uniform01(rng)), b = static_cast<float>(uniform01(rng));
        const auto e = static_cast<float>(0.002 * normal01(rng));
        c.points.push_back(i % 2 ? Vec3f(a, e, b) : Vec3f(a, b, e));
    }
    return c;
}

Params params_of(const std::string& method, const json& given) {
    return resolve_params(Registry::get().method(method)->params, given, method);
}

Keypoints detect(const std::string& method, const json& given, const Cloud& cloud,
                 uint64_t seed = 3, int threads = 1) {
    Context ctx{seed, threads};
    return Registry::get()
        .method(method)
        ->make_detector(params_of(method, given))
        ->detect(cloud, ctx);
}

Features describe(const std::string& method, const json& given, const Cloud& cloud,
                  const Keypoints& kp, uint64_t seed = 3) {
    Context ctx{seed, 1};
    return Registry::get()
        .method(method)
        ->make_descriptor(params_of(method, given))
        ->describe(cloud, kp, ctx);
}

// The message of the pcb::Error that `f` throws ("" and a test failure when it throws none).
template <class F>
std::string error_of(F f) {
    try {
        f();
    } catch (const Error& e) {
        return e.what();
    }
    ADD_FAILURE() << "no pcb::Error";
    return "";
}

#define EXPECT_HAS(text, part) EXPECT_NE(std::string(text).find(part), std::string::npos) << (text)

std::string meta_text(const std::string& patch) {
    json m = json::parse(R"({"contract": "pcbench-learned/1", "kind": "detector", "name": "t",
        "inputs": ["xyz", "feat", "nodes"], "outputs": ["kp", "score"],
        "features": ["nx", "ny", "nz", "curv"], "frame": "sensor", "units": "m",
        "score_order": "ascending",
        "preprocess": {"points": 64, "nodes": 8, "node_subset": 0.25, "normal_radius_m": 0.1}})");
    m.merge_patch(json::parse(patch));
    return m.dump();
}

TEST(LearnedMeta, ChecksNameTheFileAndTheField) {
    const auto parse = [](const std::string& patch, ModelKind kind = ModelKind::detector) {
        return error_of([&] { learned::parse_meta(meta_text(patch), "m.pt", kind); });
    };
    const learned::ModelMeta ok = learned::parse_meta(meta_text("{}"), "m.pt", ModelKind::detector);
    EXPECT_EQ(ok.preprocess.points, 64);
    EXPECT_EQ(ok.preprocess.nodes, 8);
    EXPECT_TRUE(ok.ascending);
    EXPECT_EQ(parse(R"({"kind": "upsampler"})"),
              R"(m.pt: pcbench.json/kind is "upsampler", expected "detector")");
    EXPECT_EQ(parse(R"({"contract": "x"})"),
              R"(m.pt: pcbench.json/contract is "x", expected "pcbench-learned/1")");
    EXPECT_EQ(parse(R"({"features": null})"), "m.pt: pcbench.json/features is missing");
    EXPECT_HAS(parse(R"({"features": ["nx", "rgb"]})"), "pcbench.json/features has \"rgb\"");
    EXPECT_HAS(parse(R"({"score_order": "up"})"), "pcbench.json/score_order is \"up\"");
    EXPECT_HAS(parse(R"({"units": "mm"})"), "pcbench.json/units is \"mm\"");
    EXPECT_HAS(parse(R"({"outputs": ["kp"]})"), "pcbench.json/outputs is [\"kp\"]");
    EXPECT_HAS(parse(R"({"inputs": {"xyz": "[1,N,3]"}})"), "pcbench.json/inputs is {");
    EXPECT_NO_THROW(learned::parse_meta(  // names as keys, with their descriptions
        meta_text(R"({"inputs": {"xyz": "[1,N,3]", "feat": "[1,N,4]", "nodes": "[1,M,3]"},
                      "outputs": {"kp": "[1,M,3]", "score": "[1,M] sigma, m"
}
})"),
        "m.pt", ModelKind::detector));
    EXPECT_HAS(parse(R"({"preprocess": {"points": 0}})"), "pcbench.json/preprocess/points is 0");
    EXPECT_HAS(parse(R"({"preprocess": {"node_subset": 2}})"),
               "pcbench.json/preprocess/node_subset is 2");
    EXPECT_HAS(parse(R"({"preprocess": {"normal_radius_m": null}})"),
               "pcbench.json/preprocess/normal_radius_m is missing");
    // Without features no radius is needed; a descriptor needs dim.
    EXPECT_NO_THROW(learned::parse_meta(
        meta_text(R"({"features": [], "preprocess": {"normal_radius_m": null}})"), "m.pt",
        ModelKind::detector));
    EXPECT_EQ(parse(R"({"kind": "descriptor", "outputs": ["desc"]})", ModelKind::descriptor),
              "m.pt: pcbench.json/dim is missing");
    EXPECT_HAS(error_of([] { learned::parse_meta("{\"a\": ", "m.pt", ModelKind::detector); }),
               "m.pt: pcbench.json is not valid JSON");
}

TEST(LearnedRuntime, BrokenModelFilesAreErrorsNamingTheFile) {
    const auto load = [](const std::string& path, ModelKind kind = ModelKind::detector) {
        return error_of([&] { learned::load_model(path, kind, "torchscript_detector"); });
    };
    const std::string missing = test::tiny_models_dir() + "/not_there.pt";
    EXPECT_HAS(load(missing), missing + ": no such model file");
    for (const char* corrupt : {"corrupt_random", "corrupt_truncated"}) {
        const std::string e = load(tiny_model(corrupt));
        EXPECT_HAS(e, tiny_model(corrupt) + ": not a loadable TorchScript archive");
    }
    EXPECT_HAS(load(tiny_model("no_meta")), tiny_model("no_meta") + ": no pcbench.json");
    EXPECT_HAS(load(tiny_model("bad_json")),
               tiny_model("bad_json") + ": pcbench.json is not valid");
    EXPECT_EQ(
        load(tiny_model("bad_kind")),
        tiny_model("bad_kind") + R"(: pcbench.json/kind is "upsampler", expected "detector")");
    EXPECT_HAS(load(tiny_model("det_shift"), ModelKind::descriptor),
               R"(pcbench.json/kind is "detector", expected "descriptor")");
    EXPECT_HAS(load(tiny_model("bad_contract")), "pcbench.json/contract");
    EXPECT_HAS(load(tiny_model("bad_feature")), "pcbench.json/features has \"rgb\"");
    EXPECT_HAS(load(tiny_model("bad_no_features")), "pcbench.json/features is missing");
    EXPECT_HAS(load(tiny_model("bad_no_points")), "pcbench.json/preprocess/points is missing");
    EXPECT_EQ(error_of([] { detect("torchscript_detector", json::object(), planes(50, 1)); }),
              "torchscript_detector: set `model` (a TorchScript file, docs/learned.md)");
}

TEST(LearnedRuntime, BadOutputsAreErrorsNamingTheFileAndTheOutput) {
    const Cloud cloud = planes(500, 2);
    const auto run = [&](const std::string& name) {
        return error_of([&] {
            detect("torchscript_detector", {{"model", tiny_model(name)}}, cloud);
        });
    };
    EXPECT_EQ(run("bad_shape"),
              tiny_model("bad_shape") + ": output 'score' has shape [1,30], expected [1,32]");
    EXPECT_EQ(run("bad_nan"), tiny_model("bad_nan") + ": output 'score' has 3 non-finite values");
    EXPECT_HAS(run("bad_arity"), tiny_model("bad_arity") + ": forward returned Tensor, expected");
    const Keypoints kp =
        detect("torchscript_detector", {{"model", tiny_model("det_shift")}}, cloud);
    EXPECT_EQ(
        error_of([&] {
            describe("torchscript_descriptor", {{"model", tiny_model("desc_bad_dim")}}, cloud, kp);
        }),
        tiny_model("desc_bad_dim") + ": output 'desc' has shape [1,32,8], expected [1,32,6]");
    EXPECT_EQ(
        error_of([&] {
            describe("torchscript_descriptor", {{"model", tiny_model("desc_nan")}}, cloud, kp);
        }),
        tiny_model("desc_nan") + ": output 'desc' has 256 non-finite values");
}

// Through the manifest and the runner: a broken or missing model is a failed run with the error
// in its record, the sweep goes on, and the good model's run is ok.
TEST(LearnedRuntime, BrokenModelsAreFailedRunsNotCrashes) {
    test::TempDir dir;
    json detectors = json::array();
    for (const char* m : {"det_shift", "bad_shape", "bad_nan", "corrupt_truncated", "no_meta",
                          "bad_kind", "not_there"})
        detectors.push_back({{"method", "torchscript_detector"},
                             {"label", std::string(m)},
                             {"params", {{"model", tiny_model(m)}, {"keypoints", 8}}}});
    const json manifest = {
        {"name", "learned"},
        {"seed", 4},
        {"dataset",
         {{"generator", "mesh_sample"},
          {"params", {{"mesh", "bunny00"}, {"points", 400}, {"gt_points", 400}}}}},
        {"stages", {{"detector", detectors}}},
        {"metrics", {"points_out"}}};
    test::write_text(dir.file("m.json"), manifest.dump());
    RunOptions opt;
    opt.out_dir = dir.file("out");
    opt.jobs = 2;  // worker processes, each opening libpcb_torch.so for itself
    opt.progress = false;
    const RunSummary s = run_plan(load_plan(dir.file("m.json")), opt);
    EXPECT_EQ(s.ok, 1u);
    size_t failed = 0;
    for (const auto& [id, r] : load_records(opt.out_dir)) {
        if (r.status == "ok") {
            EXPECT_EQ(r.counts.at("keypoints.detector"), 8);
            continue;
        }
        ++failed;
        EXPECT_EQ(r.status, "failed");
        EXPECT_HAS(r.error.value_or(""), test::tiny_models_dir());
    }
    EXPECT_EQ(failed, 6u);
    // Without the LibTorch module every learned run fails saying so; the CLI exits non-zero.
    const test::CommandResult r =
        test::run_command({"/usr/bin/env", "PCB_TORCH_MODULE=/nonexistent/libpcb_torch.so", PCB_CLI,
                           "run", dir.file("m.json"), "--out", dir.file("out2"), "-q"});
    EXPECT_NE(r.status, 0);
    const auto records = load_records(dir.file("out2"));
    EXPECT_EQ(records.size(), 7u);
    for (const auto& [id, rec] : records) {
        EXPECT_EQ(rec.status, "failed");
        if (rec.error->find("not_there") == std::string::npos) {  // fails before loading
            EXPECT_HAS(rec.error.value_or(""), "libpcb_torch.so could not be loaded");
        }
    }
}

// The detector's keypoints are the model's (kp = node + 0.1, sigma = 1 + node.x) at the nodes
// the harness picks, which are re-derived here from the seed through learned_input.hpp.
TEST(LearnedDetector, KeypointsAreTheModelsAtTheSeededNodes) {
    const Cloud cloud = planes(1000, 3);
    const Keypoints kp =
        detect("torchscript_detector", {{"model", tiny_model("det_shift")}}, cloud, 11);
    std::mt19937_64 rng(11);
    const learned::ModelPoints mp =
        learned::model_points(cloud.points, 256, {"nx", "ny", "nz", "curv"}, 0.05, 1, rng);
    const std::vector<size_t> nodes = learned::sample_nodes(mp.xyz, 32, 0.25, rng);
    ASSERT_EQ(kp.size(), 32u);
    for (size_t i = 0; i < kp.size(); ++i) {
        const Vec3f node = mp.xyz[nodes[i]];
        EXPECT_EQ(kp.points[i], (node.array() + 0.1f).matrix());
        EXPECT_EQ(kp.response[i], -(1.f + node.x()));
        EXPECT_EQ(kp.source_index[i], -1);
        // Every node is one of the N model points, and those are input points.
        EXPECT_NE(std::find(cloud.points.begin(), cloud.points.end(), node), cloud.points.end());
    }
    // The fixed-count protocol (largest responses) keeps the K smallest sigmas.
    const FixedCount top = select_fixed_count(kp, cloud, 5, 1);
    std::vector<float> sigma;
    for (const float r : kp.response) sigma.push_back(-r);
    std::sort(sigma.begin(), sigma.end());
    ASSERT_EQ(top.keypoints.size(), 5u);
    for (size_t i = 0; i < 5; ++i) EXPECT_EQ(-top.keypoints.response[i], sigma[i]);
}

TEST(LearnedDetector, PreprocessingFollowsTheDocumentedSteps) {
    // N points without replacement (sorted input indices), or all of a smaller cloud.
    std::mt19937_64 rng(1);
    const std::vector<size_t> subset = learned::sample_model_points(100, 40, rng);
    EXPECT_EQ(subset.size(), 40u);
    EXPECT_TRUE(std::is_sorted(subset.begin(), subset.end()));
    EXPECT_EQ(std::adjacent_find(subset.begin(), subset.end()), subset.end());
    const std::vector<size_t> whole = learned::sample_model_points(10, 25, rng);
    ASSERT_EQ(whole.size(), 10u);
    for (size_t i = 0; i < 10; ++i) EXPECT_EQ(whole[i], i);
    EXPECT_EQ(learned::sample_model_points(10, 10, rng).size(), 10u);
    // Features are our normals kernel on the whole finite cloud, the rows of the model points;
    // NaN gives 0. Here the subset (N 200 of 301) differs from the cloud, so features from the
    // subset's own neighbourhoods would differ.
    Cloud cloud = planes(300, 4);
    cloud.points.push_back(Vec3f(50, 50, 50));  // isolated: NaN normal -> 0 features
    std::mt19937_64 r2(2);
    const learned::ModelPoints mp =
        learned::model_points(cloud.points, 200, {"curv", "nz"}, 0.1, 1, r2);
    const normals::Result ref = normals::estimate(cloud.points, 0.1, Vec3f::Zero(), 1);
    ASSERT_EQ(mp.features.size(), 400u);
    EXPECT_TRUE(std::is_sorted(mp.source.begin(), mp.source.end()));
    for (size_t i = 0; i < 200; ++i) {
        const size_t s = mp.source[i];
        EXPECT_EQ(mp.xyz[i], cloud.points[s]);
        const float curv = std::isfinite(ref.curvature[s]) ? ref.curvature[s] : 0.f;
        const float nz = std::isfinite(ref.normals[s].z()) ? ref.normals[s].z() : 0.f;
        EXPECT_EQ(mp.features[i * 2], curv) << i;
        EXPECT_EQ(mp.features[i * 2 + 1], nz) << i;
    }
    const std::vector<float> whole_rows =
        learned::point_features(cloud.points, {"curv", "nz"}, 0.1, 1);
    EXPECT_EQ(whole_rows[300 * 2], 0.f);  // the isolated point
    EXPECT_EQ(whole_rows[300 * 2 + 1], 0.f);
    const normals::Result own = normals::estimate(mp.xyz, 0.1, Vec3f::Zero(), 1);
    size_t differ = 0;
    for (size_t i = 0; i < 200; ++i) differ += own.curvature[i] != ref.curvature[mp.source[i]];
    EXPECT_GT(differ, 10u);  // the subset's own neighbourhoods would give other features
    // Nodes: FPS over a subset; M > N is an error.
    std::vector<Vec3f> line;
    for (int i = 0; i < 20; ++i) line.push_back(Vec3f(float(i), 0, 0));
    std::mt19937_64 r3(3);
    const std::vector<size_t> nodes = learned::sample_nodes(line, 20, 0.25, r3);
    EXPECT_EQ(std::set<size_t>(nodes.begin(), nodes.end()).size(), 20u);  // at least M points
    EXPECT_HAS(error_of([&] { learned::sample_nodes(line, 21, 1.0, r3); }), "21 nodes");
}

TEST(LearnedDetector, SigmaThresholdAndNmsKeepTheBestFirst) {
    // Brute-force twin of select_keypoints on random keypoints.
    std::mt19937_64 rng(5);
    std::vector<float> kp, score;
    for (int i = 0; i < 200; ++i) {
        for (int c = 0; c < 3; ++c) kp.push_back(static_cast<float>(uniform01(rng)));
        score.push_back(static_cast<float>(std::floor(uniform01(rng) * 50)));  // ties
    }
    for (const bool ascending : {true, false}) {
        const std::vector<size_t> kept =
            learned::select_keypoints(kp, score, ascending, ascending ? 40.0 : 0.0, 0.15);
        std::vector<size_t> order(200), want;
        std::iota(order.begin(), order.end(), size_t{0});
        std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
            return ascending ? score[a] < score[b] : score[a] > score[b];
        });
        for (const size_t i : order) {
            if (ascending && score[i] > 40.f) continue;
            bool near = false;
            for (const size_t k : want) {
                const Vec3f d(kp[i * 3] - kp[k * 3], kp[i * 3 + 1] - kp[k * 3 + 1],
                              kp[i * 3 + 2] - kp[k * 3 + 2]);
                near = near || d.cast<double>().squaredNorm() <= 0.15 * 0.15;
            }
            if (!near) want.push_back(i);
        }
        std::sort(want.begin(), want.end());
        EXPECT_EQ(kept, want);
    }
    // Through the adapter: a descending model's response is its score, and NMS thins.
    const Cloud cloud = planes(1000, 6);
    const Keypoints desc =
        detect("torchscript_detector", {{"model", tiny_model("det_shift_desc")}}, cloud);
    for (size_t i = 0; i < desc.size(); ++i)
        EXPECT_NEAR(desc.response[i], 1.f + desc.points[i].x() - 0.1f, 1e-6);
    const Keypoints thinned = detect(
        "torchscript_detector", {{"model", tiny_model("det_shift")}, {"nms_radius_m", 0.3}}, cloud);
    EXPECT_LT(thinned.size(), 32u);
    const Keypoints below = detect("torchscript_detector",
                                   {{"model", tiny_model("det_shift")}, {"sigma_max", 1.5}}, cloud);
    for (const float r : below.response) EXPECT_LE(-r, 1.5f);
    EXPECT_HAS(error_of([&] {
                   detect("torchscript_detector",
                          {{"model", tiny_model("det_shift_desc")}, {"sigma_max", 1.5}}, cloud);
               }),
               "sigma_max applies to sigma");
}

TEST(LearnedDetector, SameSeedSameKeypointsOtherSeedOtherNodes) {
    const Cloud cloud = planes(2000, 7);
    const json given = {{"model", tiny_model("det_shift")}, {"points", 512}, {"nodes", 16}};
    const Keypoints a = detect("torchscript_detector", given, cloud, 21);
    const Keypoints b = detect("torchscript_detector", given, cloud, 21);
    const Keypoints c = detect("torchscript_detector", given, cloud, 22);
    EXPECT_EQ(a.points, b.points);
    EXPECT_EQ(a.response, b.response);
    EXPECT_NE(a.points, c.points);
    // A cloud smaller than N is given whole; features-free models work too; fewer points than
    // nodes: every point is a node.
    const Keypoints small =
        detect("torchscript_detector", {{"model", tiny_model("det_nofeat")}}, planes(100, 8));
    EXPECT_EQ(small.size(), 32u);
    const Keypoints tiny =
        detect("torchscript_detector", {{"model", tiny_model("det_nofeat")}}, planes(20, 8));
    EXPECT_EQ(tiny.size(), 20u);
}

// A model with realistic widths (Linear 7->64->128 over 16384 points, conv1d, matmul, topk,
// max, softplus) gives bitwise equal keypoints at 1 and 2 threads and from call to call. (At 2
// OpenBLAS threads its outputs were not bitwise equal to 1 thread's, so the runtime calls models
// on one thread: torchscript_runtime.cpp call_forward.) After a call the process's OpenMP thread
// count is what it was.
TEST(LearnedRuntime, OutputsAreBitwiseEqualAtOneAndTwoThreads) {
    const auto net = learned::load_model(tiny_model("det_wide"), ModelKind::detector, "test");
    std::mt19937_64 rng(9);
    std::vector<float> xyz, feat, nodes;
    for (int i = 0; i < 16384 * 3; ++i) xyz.push_back(static_cast<float>(uniform01(rng) * 20));
    for (int i = 0; i < 16384 * 4; ++i) feat.push_back(static_cast<float>(normal01(rng)));
    for (int i = 0; i < 512 * 3; ++i) nodes.push_back(static_cast<float>(uniform01(rng) * 20));
    const learned::DetectorOutput first = net->detect(xyz, feat, nodes);
    for (int call = 0; call < 4; ++call) {  // past the profiling executor's warm-up calls
        const learned::DetectorOutput again = net->detect(xyz, feat, nodes);
        EXPECT_EQ(0, std::memcmp(first.kp.data(), again.kp.data(), first.kp.size() * 4));
        EXPECT_EQ(0, std::memcmp(first.score.data(), again.score.data(), 512 * 4));
    }
    // Through the adapter, preprocessing included (normals on 16384 points), at 1 and 2 threads.
    const Cloud cloud = planes(20000, 10);
    const json given = {{"model", tiny_model("det_wide")}};
    const Keypoints a = detect("torchscript_detector", given, cloud, 5, 1);
    const Keypoints b = detect("torchscript_detector", given, cloud, 5, 2);
    ASSERT_EQ(a.size(), 512u);
    EXPECT_EQ(0, std::memcmp(a.points.data(), b.points.data(), a.size() * sizeof(Vec3f)));
    EXPECT_EQ(0, std::memcmp(a.response.data(), b.response.data(), a.size() * sizeof(float)));
    const OmpThreadsScope two(2);
    detect("torchscript_detector", given, cloud, 5, 2);
    EXPECT_EQ(omp_max_threads(), 2);
}

// desc = normalise([kp, 1, features of the nearest model point]): with N = the cloud size the
// model points are the cloud in order, so the features are the normals kernel's on the cloud.
TEST(LearnedDescriptor, RowsAreTheModelsFunctionOfKeypointsAndFeatures) {
    const Cloud cloud = planes(400, 11);
    Keypoints kp;
    for (size_t i = 0; i < cloud.size(); i += 37)
        kp.points.push_back(cloud.points[i]), kp.source_index.push_back(int64_t(i)),
            kp.response.push_back(1.f);
    kp.points.push_back(Vec3f(NAN, 0, 0)), kp.source_index.push_back(-1), kp.response.push_back(0);
    const json given = {{"model", tiny_model("desc_known")}, {"points", 400}};
    const Features f = describe("torchscript_descriptor", given, cloud, kp);
    ASSERT_EQ(f.dim, 8);
    ASSERT_EQ(f.size(), kp.size());
    EXPECT_EQ(f.descriptor, "torchscript_descriptor");
    const normals::Result ref = normals::estimate(cloud.points, 0.05, Vec3f::Zero(), 1);
    for (size_t k = 0; k + 1 < kp.size(); ++k) {
        const auto s = static_cast<size_t>(kp.source_index[k]);
        const Vec3f n = ref.normals[s];
        Eigen::Matrix<float, 8, 1> raw;
        raw << kp.points[k].x(), kp.points[k].y(), kp.points[k].z(), 1.f,
            std::isfinite(n.x()) ? n.x() : 0.f, std::isfinite(n.y()) ? n.y() : 0.f,
            std::isfinite(n.z()) ? n.z() : 0.f,
            std::isfinite(ref.curvature[s]) ? ref.curvature[s] : 0.f;
        raw.normalize();
        for (int d = 0; d < 8; ++d) EXPECT_NEAR(f.row(k)[d], raw[d], 1e-6) << k << " " << d;
    }
    for (int d = 0; d < 8; ++d) EXPECT_TRUE(std::isnan(f.row(kp.size() - 1)[d]));
    // Same seed, same rows (default N = 256: a seeded subset).
    const Features a =
        describe("torchscript_descriptor", {{"model", tiny_model("desc_known")}}, cloud, kp, 4);
    const Features b =
        describe("torchscript_descriptor", {{"model", tiny_model("desc_known")}}, cloud, kp, 4);
    EXPECT_EQ(0, std::memcmp(a.data.data(), b.data.data(), a.data.size() * sizeof(float)));
}

// Sets an environment variable for the scope, restoring it afterwards.
struct ScopedEnv {
    std::string name;
    std::optional<std::string> old;
    ScopedEnv(std::string n, const char* value) : name(std::move(n)) {
        if (const char* v = std::getenv(name.c_str())) old = v;
        value ? ::setenv(name.c_str(), value, 1) : ::unsetenv(name.c_str());
    }
    ~ScopedEnv() { old ? ::setenv(name.c_str(), old->c_str(), 1) : ::unsetenv(name.c_str()); }
};

TEST(LearnedRuntime, ModelPathsResolveAgainstModelsDirOrTheRepository) {
    {
        const ScopedEnv env("PCB_MODELS_DIR", nullptr);
        ASSERT_FALSE(repository_root().empty());
        EXPECT_EQ(resolve_model_path("usip/usip.pt"), repository_root() + "/models/usip/usip.pt");
        EXPECT_EQ(resolve_model_path("/abs/m.pt"), "/abs/m.pt");
    }
    const ScopedEnv env("PCB_MODELS_DIR", test::tiny_models_dir().c_str());
    EXPECT_EQ(resolve_model_path("det_shift.pt"), tiny_model("det_shift"));
    EXPECT_EQ(resolve_model_path("/abs/m.pt"), "/abs/m.pt");
    const Keypoints kp =
        detect("torchscript_detector", {{"model", "det_shift.pt"}}, planes(500, 12));
    EXPECT_EQ(kp.size(), 32u);
    EXPECT_HAS(error_of([] { learned::load_model("", ModelKind::detector, "usip"); }),
               "usip: set `model`");
}

TEST(LearnedRuntime, ModelsAreLoadedOncePerPathAndContent) {
    test::TempDir dir;
    const auto a = learned::load_model(tiny_model("det_nofeat"), ModelKind::detector, "t");
    const size_t loaded = learned::loaded_model_count();
    EXPECT_EQ(learned::load_model(tiny_model("det_nofeat"), ModelKind::detector, "t"), a);
    EXPECT_EQ(learned::loaded_model_count(), loaded);
    fs::copy_file(tiny_model("det_nofeat"), dir.file("m.pt"));
    const auto b = learned::load_model(dir.file("m.pt"), ModelKind::detector, "t");
    EXPECT_EQ(b->sha256(), a->sha256());
    EXPECT_EQ(learned::loaded_model_count(), loaded + 1);  // another path
    fs::remove(dir.file("m.pt"));
    fs::copy_file(tiny_model("det_shift"), dir.file("m.pt"));
    const auto c = learned::load_model(dir.file("m.pt"), ModelKind::detector, "t");
    EXPECT_NE(c->sha256(), a->sha256());
    EXPECT_EQ(learned::loaded_model_count(), loaded + 2);  // another content under that path
}

}  // namespace
}  // namespace pcb
