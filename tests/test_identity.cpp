// Identity (harness/identity.hpp): dataset keys, run ids, data/stage/aligner seeds, stage-cache
// keys, shards and view pairs, each against an independent reference: the documented canonical
// JSON written out by hand, values computed with Python's hashlib (golden), hand arithmetic and
// brute force.
#include <gtest/gtest.h>

#include <cstdlib>
#include <string>
#include <utility>
#include <vector>

#include "core/error.hpp"
#include "core/hash.hpp"
#include "core/registry.hpp"
#include "harness/identity.hpp"
#include "harness/manifest.hpp"
#include "test_util.hpp"

namespace pcb {
namespace {

using Pairs = std::vector<std::pair<size_t, size_t>>;

Params resolved(const std::string& method, const json& given) {
    return resolve_params(Registry::get().method(method)->params, given, method);
}

StageConfig stage(const std::string& name, const std::string& method, const json& given) {
    StageConfig s;
    s.stage = name, s.method = method, s.info = Registry::get().method(method);
    s.params = resolved(method, given);
    return s;
}

Params mesh_sample_params() {
    return resolve_params(Registry::get().dataset("mesh_sample")->params,
                          json{{"mesh", "bunny00"}, {"points", 200}, {"gt_points", 200}},
                          "mesh_sample");
}

TEST(Identity, DatasetKeysAreTheDocumentedCanonicalJson) {
    const Params p = mesh_sample_params();
    EXPECT_EQ(dataset_key("mesh_sample", 1, p, "bunny00"),
              R"({"generator":"mesh_sample","item":"bunny00","params":{"gt_points":200,)"
              R"("mesh":"bunny00","noise_sigma":0.0,"normalize":false,"points":200},"version":1})");
    EXPECT_EQ(dataset_pair_key("mesh_sample", 2, p, "a", "b"),
              R"({"generator":"mesh_sample","pair":["a","b"],"params":{"gt_points":200,)"
              R"("mesh":"bunny00","noise_sigma":0.0,"normalize":false,"points":200},"version":2})");
}

// Golden: sha256 of the canonical JSON below, computed with Python's hashlib (json.dumps with
// sort_keys and no spaces gives the same bytes as nlohmann's dump of a sorted json).
// A parameter added later (added_later) leaves the keys of the runs that keep its default as
// they were without it, and enters them like any other once set.
TEST(Identity, ParametersAddedLaterEnterKeysOnlyAwayFromTheirDefault) {
    const std::vector<ParamSpec> before = {param("a", 1.0, any(), "a")};
    std::vector<ParamSpec> after = before;
    after.push_back(added_later(param("b", 0.0, any(), "b")));
    const Params old_p = resolve_params(before, json::object(), "t");
    const Params kept = resolve_params(after, json::object(), "t");
    const Params set = resolve_params(after, {{"b", 0.5}}, "t");
    const Params explicit_default = resolve_params(after, {{"b", 0.0}}, "t");
    EXPECT_EQ(kept.values(), (json{{"a", 1.0}, {"b", 0.0}}));  // the method still sees it
    EXPECT_EQ(dataset_key("g", 1, kept, "i"), dataset_key("g", 1, old_p, "i"));
    EXPECT_EQ(dataset_key("g", 1, explicit_default, "i"), dataset_key("g", 1, old_p, "i"));
    EXPECT_NE(dataset_key("g", 1, set, "i"), dataset_key("g", 1, old_p, "i"));
    EXPECT_EQ(dataset_key("g", 1, set, "i"),
              R"({"generator":"g","item":"i","params":{"a":1.0,"b":0.5},"version":1})");
    // room_scan's Kinect effects were added this way: the default views keep their keys.
    const DatasetInfo& room = *Registry::get().dataset("room_scan");
    const Params defaults = resolve_params(room.params, json::object(), "t");
    for (const char* name :
         {"projector_baseline_m", "dark_dropout", "dark_threshold", "grazing_dropout_deg",
          "depth_resolution_m", "invalid_left_px", "invalid_right_px"}) {
        EXPECT_TRUE(defaults.values().contains(name)) << name;
        EXPECT_FALSE(defaults.identity_values().contains(name)) << name;
    }
}

TEST(Identity, RunIdIsTheSha256OfTheCanonicalJson) {
    const std::string key = dataset_key("mesh_sample", 1, mesh_sample_params(), "bunny00");
    const std::vector<StageConfig> stages = {stage("filter", "voxel_grid_pcl", {{"leaf_m", 0.05}})};
    ASSERT_EQ(stages[0].info->version, 1);
    const std::string canon =
        R"({"dataset":{"generator":"mesh_sample","item":"bunny00","params":{"gt_points":200,)"
        R"("mesh":"bunny00","noise_sigma":0.0,"normalize":false,"points":200},"version":1},)"
        R"("seed":7,"stages":[{"method":"voxel_grid_pcl","params":{"leaf_m":0.05,"min_points":0},)"
        R"("stage":"filter","version":1}]})";
    EXPECT_EQ(run_id(key, 7, stages), sha256_hex(canon).substr(0, 16));
    EXPECT_EQ(run_id(key, 7, stages), "41537ecfec11c6dc");
    // Another seed or stage parameter names another run.
    EXPECT_NE(run_id(key, 8, stages), run_id(key, 7, stages));
    EXPECT_NE(run_id(key, 7, {stage("filter", "voxel_grid_pcl", {{"leaf_m", 0.06}})}),
              run_id(key, 7, stages));
    // Labels and pointers are not part of it.
    std::vector<StageConfig> labelled = stages;
    labelled[0].label = "voxel 5 cm", labelled[0].pointer = "/stages/filter/3";
    EXPECT_EQ(run_id(key, 7, labelled), run_id(key, 7, stages));
    // The content hash of a file the stage names is (golden from Python's hashlib with the file
    // "print(1)\n" named a.py), and another content names another run.
    std::vector<StageConfig> with_file = stages;
    with_file[0].files = {{"a.py", sha256_hex("print(1)\n")}};
    EXPECT_EQ(run_id(key, 7, with_file), "a8d15f19291a96da");
    with_file[0].files = {{"a.py", sha256_hex("print(2)\n")}};
    EXPECT_NE(run_id(key, 7, with_file), "a8d15f19291a96da");
}

// A learned method's model enters the run id by content under the path as written: the same
// model file under another models folder (another machine: PCB_MODELS_DIR elsewhere) gives the
// same run id, another content under the same name another run id, and an absolute path is
// hashed as is.
TEST(Identity, ModelContentEntersTheRunIdUnderThePathAsWritten) {
    const test::TempDir here, there, other;
    for (const auto* d : {&here, &there}) test::write_text(d->file("m.pt"), "model one");
    test::write_text(other.file("m.pt"), "model two");
    const ojson m = ojson::parse(R"({"name": "t", "seed": 3,
        "dataset": {"generator": "mesh_sample", "params": {"mesh": "bunny00", "points": 200,
                    "gt_points": 200}},
        "stages": {"kp": [{"method": "torchscript_detector", "params": {"model": "m.pt"}}]},
        "metrics": ["points_out"]})");
    const char* old = std::getenv("PCB_MODELS_DIR");
    const std::string saved = old ? old : "";
    auto plan_in = [&](const test::TempDir& d) {
        ::setenv("PCB_MODELS_DIR", d.path.c_str(), 1);
        return make_plan(m, "t.json");
    };
    const Plan a = plan_in(here), b = plan_in(there), c = plan_in(other);
    old ? ::setenv("PCB_MODELS_DIR", saved.c_str(), 1) : ::unsetenv("PCB_MODELS_DIR");
    ASSERT_EQ(a.runs.size(), 1u);
    EXPECT_EQ(a.runs[0].stages[0].files, (json{{"m.pt", sha256_hex("model one")}}));
    EXPECT_EQ(a.runs[0].run_id, b.runs[0].run_id);
    EXPECT_NE(a.runs[0].run_id, c.runs[0].run_id);
    ojson absolute = m;
    absolute["stages"]["kp"][0]["params"]["model"] = other.file("m.pt");
    const Plan d = make_plan(absolute, "t.json");
    EXPECT_EQ(d.runs[0].stages[0].files, (json{{other.file("m.pt"), sha256_hex("model two")}}));
}

// The metric list is not part of the run id: a metric added to a manifest keeps every run id (the
// stored runs are scored with it), while the record's metric_entries tell which metrics it holds.
TEST(Identity, MetricsDoNotEnterTheRunIdButHaveEntries) {
    ojson m = ojson::parse(R"({"name": "t", "seed": 3,
        "dataset": {"generator": "mesh_sample", "params": {"mesh": "bunny00", "points": 200,
                    "gt_points": 200}},
        "stages": {"filter": [{"method": "voxel_grid_pcl", "params": {"leaf_m": 0.05}}]},
        "metrics": ["chamfer_l1_avg"]})");
    const Plan one = make_plan(m, "t.json");
    m["metrics"].push_back("hausdorff");
    const Plan two = make_plan(m, "t.json");
    ASSERT_EQ(one.runs.size(), 1u);
    EXPECT_EQ(one.runs[0].run_id, two.runs[0].run_id);
    EXPECT_EQ(one.runs[0].seed, two.runs[0].seed);
    EXPECT_EQ(metric_entry(two.metrics[0]),
              R"({"metric":"chamfer_l1_avg","params":{},"version":1})");
    EXPECT_NE(metric_entry(two.metrics[0]), metric_entry(two.metrics[1]));
}

// Golden: splitmix64(7 ^ first 64 bits of sha256("abc")), computed with Python's hashlib.
TEST(Identity, SeedsAreDerivedFromTheManifestSeedAndTheKey) {
    EXPECT_EQ(hash64("abc"), 0xba7816bf8f01cfeaULL);  // FIPS 180-4 "abc" digest, first 8 bytes
    EXPECT_EQ(data_seed(7, "abc"), 905568999254573964ULL);
    EXPECT_EQ(run_seed(7, "abc"), 905568999254573964ULL);
    pcb::Run intrinsic;  // one item holding two views: B's seed comes from A's
    intrinsic.data_seed = 7;
    EXPECT_EQ(view_b_seed(intrinsic), 9154286387881285410ULL);  // splitmix64(7 ^ hash64("/b"))
    pcb::Run pair = intrinsic;  // a pair of views of a sequence: B's own seed
    pair.dataset.view_a = "v0", pair.dataset.view_b = "v1";
    pair.data_seed_b = 99;
    EXPECT_EQ(view_b_seed(pair), 99u);
}

TEST(Identity, StageSeedsDependOnTheChainUpToTheStageOnly) {
    const auto gng = stage("pre", "voxel_grid_pcl", {{"leaf_m", 0.05}});
    const std::vector<StageConfig> a = {gng, stage("kp", "random", {{"count", 10}})};
    const std::vector<StageConfig> b = {gng, stage("kp", "uniform", {{"leaf_m", 0.1}})};
    EXPECT_EQ(chain_key(a, 1), stage_chain_entry(gng));
    EXPECT_EQ(chain_key(a, 2), stage_chain_entry(a[0]) + stage_chain_entry(a[1]));
    EXPECT_EQ(chain_key(a, 1), chain_key(b, 1));
    EXPECT_EQ(stage_seed(5, chain_key(a, 1)), stage_seed(5, chain_key(b, 1)));
    EXPECT_NE(stage_seed(5, chain_key(a, 2)), stage_seed(5, chain_key(b, 2)));
    EXPECT_NE(stage_seed(5, chain_key(a, 1)), stage_seed(6, chain_key(a, 1)));
    // The documented derivations, spelled out.
    const std::string chain = chain_key(a, 2);
    EXPECT_EQ(stage_seed(5, chain), splitmix64(5 ^ hash64(chain)));
    EXPECT_EQ(fixed_count_seed(5, chain), splitmix64(5 ^ hash64(chain + "/fixed")));
    EXPECT_EQ(aligner_seed(5, 9, chain), splitmix64(5 ^ hash64(chain + "/pair/9")));
    EXPECT_NE(aligner_seed(5, 9, chain), aligner_seed(5, 10, chain));
}

TEST(Identity, StageCacheKeysCoverCloudStagesDetectorsAndDescriptorsOfBothViews) {
    pcb::Run r;
    r.data_seed = 3;
    r.dataset.view_a = "v0", r.dataset.view_b = "v1";
    r.data_seed_b = 4;
    r.stages = {stage("pre", "voxel_grid_pcl", {{"leaf_m", 0.05}}),
                stage("kp", "random", {{"count", 10}}), stage("d", "fpfh", json::object()),
                stage("reg", "ransac", json::object())};
    const std::string c1 = chain_key(r.stages, 1), c2 = chain_key(r.stages, 2),
                      c3 = chain_key(r.stages, 3);
    // `random` reads its seed: no detection key; the aligner is not cached.
    EXPECT_EQ(stage_cache_keys(r), (std::vector<std::string>{"3|" + c1, "4|" + c1, "3|" + c2,
                                                             "4|" + c2, "3|" + c3, "4|" + c3}));
    EXPECT_EQ(stage_cache_key(3, c1), "3|" + c1);
    // A seed-free detector adds its detections' key, the same for every fixed-count setting.
    r.stages[1] = stage("kp", "iss", {{"keypoints", 16}});
    const std::vector<std::string> keys = stage_cache_keys(r);
    ASSERT_EQ(keys.size(), 8u);
    EXPECT_EQ(keys[2], detection_cache_key(3, c1, r.stages[1]));
    EXPECT_EQ(keys[3], detection_cache_key(4, c1, r.stages[1]));
    pcb::Run other = r;
    other.stages[1] = stage("kp", "iss", {{"keypoints", 256}, {"keypoint_order", "random"}});
    EXPECT_EQ(stage_cache_keys(other)[2], keys[2]);
    other.stages[1] = stage("kp", "iss", {{"keypoints", 0}, {"keypoint_padding", false}});
    EXPECT_EQ(stage_cache_keys(other)[2], keys[2]) << "keep-all and the cap share it too";
    EXPECT_NE(chain_key(other.stages, 2), chain_key(r.stages, 2));
    other.stages[1] = stage("kp", "iss", {{"keypoints", 16}, {"salient_radius_m", 0.2}});
    EXPECT_NE(stage_cache_keys(other)[2], keys[2]);
}

TEST(Identity, ShardsSplitByTheFirstEightHexDigits) {
    EXPECT_EQ(shard_of("0000000a00000000", 3), 10 % 3);
    EXPECT_EQ(shard_of("ffffffff12345678", 7), static_cast<int>(4294967295ULL % 7));
    EXPECT_EQ(shard_of("00000000ffffffff", 5), 0);  // digits past the eighth do not count
    EXPECT_EQ(shard_of("deadbeef00000000", 1), 0);
}

TEST(Identity, ViewPairsByGap) {
    PairRule gap;
    gap.gap = 2;
    EXPECT_EQ(view_pairs(gap, 5, {}), (Pairs{{0, 2}, {1, 3}, {2, 4}}));
    EXPECT_TRUE(view_pairs(gap, 2, {}).empty());
}

TEST(Identity, ViewPairsByDistanceMatchBruteForceAndLimitSpreadsEvenly) {
    std::vector<Vec3d> at;
    for (int i = 0; i < 12; ++i) at.emplace_back(1.5 * i, (i % 3) * 0.5, 0.0);
    PairRule near;
    near.max_distance_m = 4.0;
    near.min_distance_m = 1.0;
    Pairs brute;
    for (size_t i = 0; i < at.size(); ++i)
        for (size_t j = i + 1; j < at.size(); ++j) {
            const double d = (at[i] - at[j]).norm();
            if (d >= 1.0 && d < 4.0) brute.emplace_back(i, j);
        }
    ASSERT_GT(brute.size(), 10u);
    EXPECT_EQ(view_pairs(near, at.size(), at), brute);
    near.limit = 4;  // pairs k * n / 4 for k = 0..3
    const size_t n = brute.size();
    EXPECT_EQ(view_pairs(near, at.size(), at),
              (Pairs{brute[0], brute[n / 4], brute[2 * n / 4], brute[3 * n / 4]}));
    EXPECT_THROW(view_pairs(near, at.size() + 1, at), Error);  // a position for every view
}

}  // namespace
}  // namespace pcb
