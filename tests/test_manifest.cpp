// Manifest parsing, validation and expansion (docs/design.md "Manifest", "Runs"): expansion
// semantics of params / grid / zip / sweep / datasets / stages, run ids (stability, what changes
// them, an independent recomputation from the documented canonical JSON, a golden value), and
// every validation error with its file name and exact JSON pointer. Everything goes through
// pcb::make_plan on inline manifests; no data is generated.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <set>
#include <string>
#include <tuple>
#include <vector>

#include "core/error.hpp"
#include "core/hash.hpp"
#include "core/registry.hpp"
#include "harness/labels.hpp"
#include "harness/manifest.hpp"
#include "harness/pipeline.hpp"

namespace {

using pcb::json;
using pcb::ojson;

pcb::Plan plan_of(const ojson& m) { return pcb::make_plan(m, "m.json"); }
pcb::Plan plan_of(const char* text) { return plan_of(ojson::parse(text)); }

// A tiny valid manifest: one dataset item, two filter entries, two metrics -> 2 runs.
ojson base() {
    return ojson::parse(R"({
        "name": "t",
        "seed": 7,
        "dataset": {"generator": "mesh_sample",
                    "params": {"mesh": "bunny00", "points": 200, "gt_points": 200}},
        "stages": {"filter": [
            {"method": "voxel_grid_pcl", "params": {"leaf_m": 0.05}},
            {"method": "random_sample", "params": {"points": 50}}
        ]},
        "metrics": ["chamfer_l1_avg", "hausdorff"]
    })");
}

// `m` with the value at JSON pointer `ptr` set (created when missing).
ojson with(ojson m, const std::string& ptr, const ojson& value) {
    m[ojson::json_pointer(ptr)] = value;
    return m;
}

// `m` without the key at JSON pointer `ptr`.
ojson without(ojson m, const std::string& ptr) {
    const ojson::json_pointer p(ptr);
    m.at(p.parent_pointer()).erase(p.back());
    return m;
}

std::vector<std::string> ids(const pcb::Plan& p) {
    std::vector<std::string> out;
    for (const auto& r : p.runs) out.push_back(r.run_id);
    return out;
}

// Passes when make_plan(m, "m.json") throws a pcb::ManifestError whose message contains
// "m.json: <pointer>: " (the documented "<file>: <JSON pointer>: <what>" form, so the pointer is
// matched exactly; with `or_below`, a pointer inside <pointer> also passes) and every one of
// `pieces`.
::testing::AssertionResult fails_at(const ojson& m, const std::string& pointer,
                                    std::initializer_list<std::string> pieces = {},
                                    bool or_below = false) {
    try {
        pcb::make_plan(m, "m.json");
    } catch (const pcb::ManifestError& e) {
        const std::string msg = e.what();
        const std::string head = "m.json: " + pointer + ": ";
        const bool below = or_below && msg.find("m.json: " + pointer + "/") != std::string::npos;
        if (msg.find(head) == std::string::npos && !below)
            return ::testing::AssertionFailure() << "message lacks \"" << head << "\": " << msg;
        for (const auto& p : pieces)
            if (msg.find(p) == std::string::npos)
                return ::testing::AssertionFailure() << "message lacks \"" << p << "\": " << msg;
        return ::testing::AssertionSuccess() << msg;
    } catch (const std::exception& e) {
        return ::testing::AssertionFailure()
               << "threw something else than pcb::ManifestError: " << e.what();
    }
    return ::testing::AssertionFailure() << "no error for " << m.dump();
}

bool is_hex16(const std::string& s) {
    if (s.size() != 16) return false;
    for (char c : s)
        if (!((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'))) return false;
    return true;
}

// ---------------------------------------------------------------------------------------------
// SHA-256 itself (FIPS 180-4 / NIST example vectors).

TEST(ManifestHash, Sha256FipsVectors) {
    EXPECT_EQ(pcb::sha256_hex("abc"),
              "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
    EXPECT_EQ(pcb::sha256_hex(""),
              "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
    EXPECT_EQ(pcb::sha256_hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
              "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
}

// ---------------------------------------------------------------------------------------------
// Expansion.

TEST(ManifestExpand, ParamsFixValuesAndDefaultsFillTheRest) {
    const pcb::Plan p = plan_of(base());
    EXPECT_EQ(p.name, "t");
    EXPECT_EQ(p.file, "m.json");
    EXPECT_EQ(p.seed, 7u);
    ASSERT_EQ(p.stage_names, std::vector<std::string>{"filter"});
    ASSERT_EQ(p.runs.size(), 2u);
    ASSERT_EQ(p.metrics.size(), 2u);
    EXPECT_EQ(p.metrics[0].name, "chamfer_l1_avg");
    EXPECT_EQ(p.metrics[1].name, "hausdorff");

    const pcb::Run& v = p.runs[0];
    EXPECT_EQ(v.index, 0u);
    EXPECT_EQ(v.dataset.generator, "mesh_sample");
    EXPECT_EQ(v.dataset.item, "bunny00");
    EXPECT_EQ(v.dataset.params.values(),
              json::parse(R"({"mesh": "bunny00", "points": 200, "gt_points": 200,
                              "noise_sigma": 0.0, "normalize": false})"));
    ASSERT_EQ(v.stages.size(), 1u);
    EXPECT_EQ(v.stages[0].stage, "filter");
    EXPECT_EQ(v.stages[0].method, "voxel_grid_pcl");
    EXPECT_DOUBLE_EQ(v.stages[0].params.real("leaf_m"), 0.05);
    EXPECT_EQ(v.stages[0].params.integer("min_points"), 0);  // default
    EXPECT_EQ(v.stages[0].params.values().size(), 2u);

    const pcb::Run& r = p.runs[1];
    EXPECT_EQ(r.index, 1u);
    EXPECT_EQ(r.stages[0].method, "random_sample");
    EXPECT_EQ(r.stages[0].params.integer("points"), 50);
    EXPECT_DOUBLE_EQ(r.stages[0].params.real("ratio"), 0.5);  // default

    // Axes: dataset label, generator, item, every dataset param; per stage label, method and
    // every resolved param.
    EXPECT_EQ(v.axes["dataset"], "mesh_sample");
    EXPECT_EQ(v.axes["dataset.generator"], "mesh_sample");
    EXPECT_EQ(v.axes["dataset.item"], "bunny00");
    EXPECT_EQ(v.axes["dataset.mesh"], "bunny00");
    EXPECT_EQ(v.axes["dataset.points"], 200);
    EXPECT_EQ(v.axes["dataset.gt_points"], 200);
    EXPECT_EQ(v.axes["dataset.noise_sigma"], 0.0);
    EXPECT_EQ(v.axes["dataset.normalize"], false);
    EXPECT_EQ(v.axes["filter"], "voxel_grid_pcl");  // nothing varied: the method name
    EXPECT_EQ(v.axes["filter.method"], "voxel_grid_pcl");
    EXPECT_EQ(v.axes["filter.leaf_m"], 0.05);
    EXPECT_EQ(v.axes["filter.min_points"], 0);
    EXPECT_FALSE(v.axes.contains("filter.ratio"));
    EXPECT_EQ(r.axes["filter"], "random_sample");
    EXPECT_EQ(r.axes["filter.method"], "random_sample");
    EXPECT_EQ(r.axes["filter.points"], 50);
    EXPECT_EQ(r.axes["filter.ratio"], 0.5);
    EXPECT_FALSE(r.axes.contains("filter.leaf_m"));

    // axis_names: every axis key of the runs, in first-seen order.
    const std::vector<std::string> expected_axes = {
        "dataset",       "dataset.generator",   "dataset.item",      "dataset.gt_points",
        "dataset.mesh",  "dataset.noise_sigma", "dataset.normalize", "dataset.points",
        "filter",        "filter.method",       "filter.leaf_m",     "filter.min_points",
        "filter.points", "filter.ratio"};
    EXPECT_EQ(p.axis_names, expected_axes);
}

TEST(ManifestExpand, GridIsCartesianProductLastKeyFastest) {
    const pcb::Plan p = plan_of(with(base(), "/stages/filter", ojson::parse(R"([
        {"method": "voxel_grid_pcl", "grid": {"leaf_m": [0.1, 0.2], "min_points": [0, 2, 5]}}
    ])")));
    ASSERT_EQ(p.runs.size(), 6u);
    const std::vector<std::pair<double, int>> expected = {{0.1, 0}, {0.1, 2}, {0.1, 5},
                                                          {0.2, 0}, {0.2, 2}, {0.2, 5}};
    for (size_t i = 0; i < 6; ++i) {
        const auto& r = p.runs[i];
        EXPECT_EQ(r.index, i);
        EXPECT_DOUBLE_EQ(r.stages[0].params.real("leaf_m"), expected[i].first) << i;
        EXPECT_EQ(r.stages[0].params.integer("min_points"), expected[i].second) << i;
        EXPECT_EQ(r.axes["filter.leaf_m"], expected[i].first) << i;
        EXPECT_EQ(r.axes["filter.min_points"], expected[i].second) << i;
    }
    // Default label: method, then "k=v" for each varied parameter.
    EXPECT_EQ(p.runs[0].axes["filter"], "voxel_grid_pcl leaf_m=0.1 min_points=0");
    EXPECT_EQ(p.runs[5].axes["filter"], "voxel_grid_pcl leaf_m=0.2 min_points=5");
    EXPECT_EQ(p.runs[5].stages[0].label, "voxel_grid_pcl leaf_m=0.2 min_points=5");
}

TEST(ManifestExpand, ZipVariesListsTogether) {
    const pcb::Plan p = plan_of(with(base(), "/stages/filter", ojson::parse(R"([
        {"method": "voxel_grid_pcl", "zip": {"leaf_m": [0.1, 0.2, 0.3], "min_points": [1, 2, 3]}}
    ])")));
    ASSERT_EQ(p.runs.size(), 3u);
    const double leaf[] = {0.1, 0.2, 0.3};
    for (size_t i = 0; i < 3; ++i) {
        EXPECT_DOUBLE_EQ(p.runs[i].stages[0].params.real("leaf_m"), leaf[i]);
        EXPECT_EQ(p.runs[i].stages[0].params.integer("min_points"), static_cast<int>(i) + 1);
    }
    EXPECT_EQ(p.runs[0].axes["filter"], "voxel_grid_pcl leaf_m=0.1 min_points=1");
    EXPECT_EQ(p.runs[2].axes["filter"], "voxel_grid_pcl leaf_m=0.3 min_points=3");
}

TEST(ManifestExpand, ZipTimesGrid) {
    const pcb::Plan p = plan_of(with(base(), "/stages/filter", ojson::parse(R"([
        {"method": "voxel_grid_pcl", "zip": {"leaf_m": [0.1, 0.2]}, "grid": {"min_points": [0, 5]}}
    ])")));
    ASSERT_EQ(p.runs.size(), 4u);
    std::set<std::pair<double, int64_t>> got;
    for (const auto& r : p.runs)
        got.emplace(r.stages[0].params.real("leaf_m"), r.stages[0].params.integer("min_points"));
    const std::set<std::pair<double, int64_t>> expected = {{0.1, 0}, {0.1, 5}, {0.2, 0}, {0.2, 5}};
    EXPECT_EQ(got, expected);
}

// expand.hpp: Expanded::varying lists "names set by grid or zip, in manifest order", and the
// default label follows it: here grid comes before zip in the entry.
TEST(ManifestExpand, DefaultLabelNamesVariedParamsInManifestOrder) {
    const pcb::Plan p = plan_of(with(base(), "/stages/filter", ojson::parse(R"([
        {"method": "voxel_grid_pcl", "grid": {"min_points": [0, 2]}, "zip": {"leaf_m": [0.1, 0.2]}}
    ])")));
    ASSERT_EQ(p.runs.size(), 4u);
    EXPECT_EQ(p.runs[0].stages[0].label, "voxel_grid_pcl min_points=0 leaf_m=0.1");
}

TEST(ManifestExpand, DatasetZipAndGrid) {
    const pcb::Plan p = plan_of(with(base(), "/dataset", ojson::parse(R"(
        {"generator": "mesh_sample", "params": {"mesh": "sphere"},
         "zip": {"points": [200, 300], "gt_points": [200, 300]},
         "grid": {"noise_sigma": [0.0, 0.01]}}
    )")));
    ASSERT_EQ(p.runs.size(), 8u);  // (2 zip rows x 2 grid values) x 2 filter entries
    std::set<std::tuple<int64_t, int64_t, double>> got;
    for (const auto& r : p.runs) {
        EXPECT_EQ(r.dataset.item, "sphere");
        EXPECT_EQ(r.dataset.params.integer("points"), r.dataset.params.integer("gt_points"));
        got.emplace(r.dataset.params.integer("points"), r.dataset.params.integer("gt_points"),
                    r.dataset.params.real("noise_sigma"));
        EXPECT_EQ(r.axes["dataset.points"], r.dataset.params.integer("points"));
    }
    const std::set<std::tuple<int64_t, int64_t, double>> expected = {
        {200, 200, 0.0}, {200, 200, 0.01}, {300, 300, 0.0}, {300, 300, 0.01}};
    EXPECT_EQ(got, expected);
    // Default dataset label names the varied parameters.
    std::set<std::string> labels;
    for (const auto& r : p.runs) labels.insert(r.axes["dataset"].get<std::string>());
    EXPECT_TRUE(labels.count("mesh_sample points=300 gt_points=300 noise_sigma=0.01")) << [&] {
        std::string s;
        for (const auto& l : labels) s += "[" + l + "] ";
        return s;
    }();
}

TEST(ManifestExpand, SweepCrossesEveryEntryOfTheStage) {
    ojson m = with(base(), "/stages/filter", ojson::parse(R"([
        {"method": "voxel_grid_pcl", "params": {"min_points": 0}},
        {"method": "voxel_grid_pcl", "params": {"min_points": 3}}
    ])"));
    m["sweep"] = ojson::parse(R"({"filter.leaf_m": [0.1, 0.2, 0.4]})");
    const pcb::Plan p = plan_of(m);
    ASSERT_EQ(p.runs.size(), 6u);
    std::set<std::pair<double, int64_t>> got;
    for (const auto& r : p.runs) {
        got.emplace(r.stages[0].params.real("leaf_m"), r.stages[0].params.integer("min_points"));
        EXPECT_EQ(r.axes["filter.leaf_m"], r.stages[0].params.real("leaf_m"));
    }
    const std::set<std::pair<double, int64_t>> expected = {{0.1, 0}, {0.1, 3}, {0.2, 0},
                                                           {0.2, 3}, {0.4, 0}, {0.4, 3}};
    EXPECT_EQ(got, expected);
}

TEST(ManifestExpand, SweepOfADatasetParamCrossesEveryDataset) {
    ojson m = without(base(), "/dataset");
    m["datasets"] = ojson::parse(R"([
        {"generator": "mesh_sample", "params": {"mesh": "bunny00", "points": 200, "gt_points": 200}},
        {"generator": "mesh_sample", "params": {"mesh": "sphere", "points": 200, "gt_points": 200}}
    ])");
    m["stages"]["filter"] = ojson::parse(R"([{"method": "identity"}])");
    m["sweep"] = ojson::parse(R"({"dataset.noise_sigma": [0.0, 0.01]})");
    const pcb::Plan p = plan_of(m);
    ASSERT_EQ(p.runs.size(), 4u);
    std::set<std::pair<std::string, double>> got;
    for (const auto& r : p.runs) {
        got.emplace(r.dataset.item, r.dataset.params.real("noise_sigma"));
        EXPECT_EQ(r.axes["dataset.noise_sigma"], r.dataset.params.real("noise_sigma"));
        EXPECT_EQ(r.axes["dataset.item"], r.dataset.item);
    }
    const std::set<std::pair<std::string, double>> expected = {
        {"bunny00", 0.0}, {"bunny00", 0.01}, {"sphere", 0.0}, {"sphere", 0.01}};
    EXPECT_EQ(got, expected);
}

TEST(ManifestExpand, DatasetsListOfSeveralEntries) {
    ojson m = without(base(), "/dataset");
    m["datasets"] = ojson::parse(R"([
        {"generator": "mesh_sample", "label": "bunny", "params": {"mesh": "bunny00", "points": 200, "gt_points": 200}},
        {"generator": "mesh_sample", "label": "sphere", "params": {"mesh": "sphere", "points": 200, "gt_points": 200}},
        {"generator": "mesh_sample", "label": "cow", "params": {"mesh": "cow", "points": 200, "gt_points": 200}}
    ])");
    const pcb::Plan p = plan_of(m);
    ASSERT_EQ(p.runs.size(), 6u);  // 3 datasets x 2 filter entries, datasets slowest
    const char* items[] = {"bunny00", "sphere", "cow"};
    const char* labels[] = {"bunny", "sphere", "cow"};
    const char* methods[] = {"voxel_grid_pcl", "random_sample"};
    for (size_t i = 0; i < 6; ++i) {
        EXPECT_EQ(p.runs[i].dataset.item, items[i / 2]) << i;
        EXPECT_EQ(p.runs[i].axes["dataset"], labels[i / 2]) << i;
        EXPECT_EQ(p.runs[i].dataset.pointer, "/datasets/" + std::to_string(i / 2)) << i;
        EXPECT_EQ(p.runs[i].stages[0].method, methods[i % 2]) << i;
    }
}

TEST(ManifestExpand, EntryDatasetsRestrictItToThoseLabels) {
    // Different scales per dataset: the same label with other parameters on other datasets.
    ojson m = without(base(), "/dataset");
    m["datasets"] = ojson::parse(R"([
        {"generator": "mesh_sample", "label": "bunny", "params": {"mesh": "bunny00", "points": 200, "gt_points": 200}},
        {"generator": "mesh_sample", "label": "sphere", "params": {"mesh": "sphere", "points": 200, "gt_points": 200}},
        {"generator": "mesh_sample", "label": "cow", "params": {"mesh": "cow", "points": 200, "gt_points": 200}}
    ])");
    m["stages"]["filter"] = ojson::parse(R"([
        {"method": "voxel_grid_pcl", "label": "voxel", "params": {"leaf_m": 0.05}, "datasets": ["bunny", "cow"]},
        {"method": "voxel_grid_pcl", "label": "voxel", "params": {"leaf_m": 0.1}, "datasets": ["sphere"]},
        {"method": "random_sample", "params": {"points": 50}}
    ])");
    const pcb::Plan p = plan_of(m);
    ASSERT_EQ(p.runs.size(), 6u);  // per dataset: its voxel entry and random_sample
    const char* labels[] = {"bunny", "bunny", "sphere", "sphere", "cow", "cow"};
    const double leaves[] = {0.05, 0, 0.1, 0, 0.05, 0};
    for (size_t i = 0; i < 6; ++i) {
        EXPECT_EQ(p.runs[i].axes["dataset"], labels[i]) << i;
        if (leaves[i] == 0) {
            EXPECT_EQ(p.runs[i].stages[0].method, "random_sample") << i;
        } else {
            EXPECT_EQ(p.runs[i].axes["filter"], "voxel") << i;
            EXPECT_EQ(p.runs[i].stages[0].params.real("leaf_m"), leaves[i]) << i;
        }
    }
    // The restriction is not part of the run: same id as the unrestricted entry's run.
    ojson plain = m;
    plain["stages"]["filter"] =
        ojson::parse(R"([{"method": "voxel_grid_pcl", "params": {"leaf_m": 0.05}}])");
    EXPECT_EQ(plan_of(plain).runs[0].run_id, p.runs[0].run_id);

    EXPECT_TRUE(fails_at(
        with(m, "/stages/filter/1/datasets", ojson::parse(R"(["sphere", "sphear"])")),
        "/stages/filter/1/datasets/1", {"no dataset is labelled 'sphear'", "bunny, cow, sphere"}));
    EXPECT_TRUE(fails_at(with(m, "/stages/filter/1/datasets", ojson::array()),
                         "/stages/filter/1/datasets", {"non-empty list"}));
    EXPECT_TRUE(fails_at(with(m, "/stages/filter/1/datasets", ojson::parse("[3]")),
                         "/stages/filter/1/datasets/0", {"dataset label"}));
    EXPECT_TRUE(
        fails_at(with(m, "/stages/filter/1/datasets", "sphere"), "/stages/filter/1/datasets"));
}

TEST(ManifestExpand, MetricDatasetsScoreOnlyThoseLabels) {
    // One metric with another parameter per dataset scale: each entry scores its own datasets.
    ojson m = without(base(), "/dataset");
    m["datasets"] = ojson::parse(R"([
        {"generator": "mesh_sample", "label": "bunny", "params": {"mesh": "bunny00", "points": 200, "gt_points": 200}},
        {"generator": "mesh_sample", "label": "sphere", "params": {"mesh": "sphere", "points": 200, "gt_points": 200}}
    ])");
    m["metrics"] = ojson::parse(R"([
        {"metric": "fscore", "params": {"tau": 0.01}, "datasets": ["bunny"]},
        {"metric": "fscore", "params": {"tau": 0.02}, "datasets": ["sphere"]},
        "hausdorff"
    ])");
    const pcb::Plan p = plan_of(m);
    ASSERT_EQ(p.runs.size(), 4u);
    for (const auto& r : p.runs) {
        const auto metrics = pcb::all_metrics(p, r);
        ASSERT_EQ(metrics.size(), 2u);
        const bool bunny = r.dataset.label == "bunny";
        EXPECT_EQ(metrics[0]->params.real("tau"), bunny ? 0.01 : 0.02) << r.dataset.label;
        EXPECT_EQ(metrics[1]->name, "hausdorff");
    }
    EXPECT_TRUE(fails_at(with(m, "/metrics/1/datasets", ojson::parse(R"(["Sphere"])")),
                         "/metrics/1/datasets/0", {"no dataset is labelled 'Sphere'"}));
    EXPECT_TRUE(fails_at(with(m, "/metrics/1/datasets", ojson::object()), "/metrics/1/datasets"));
}

TEST(ManifestExpand, StagesMakeAProductFirstStageSlowest) {
    ojson m = base();
    m["stages"] = ojson::parse(R"({
        "pre": [{"method": "identity"}, {"method": "random_sample", "params": {"ratio": 0.5}}],
        "filter": [{"method": "voxel_grid_pcl", "grid": {"leaf_m": [0.1, 0.2, 0.3]}}]
    })");
    const pcb::Plan p = plan_of(m);
    const std::vector<std::string> stage_names = {"pre", "filter"};
    EXPECT_EQ(p.stage_names, stage_names);
    ASSERT_EQ(p.runs.size(), 6u);
    const char* pre[] = {"identity", "random_sample"};
    const double leaf[] = {0.1, 0.2, 0.3};
    for (size_t i = 0; i < 6; ++i) {
        const auto& r = p.runs[i];
        ASSERT_EQ(r.stages.size(), 2u);
        EXPECT_EQ(r.stages[0].stage, "pre");
        EXPECT_EQ(r.stages[1].stage, "filter");
        EXPECT_EQ(r.stages[0].method, pre[i / 3]) << i;
        EXPECT_EQ(r.axes["pre.method"], pre[i / 3]) << i;
        EXPECT_DOUBLE_EQ(r.stages[1].params.real("leaf_m"), leaf[i % 3]) << i;
        EXPECT_EQ(r.axes["filter.leaf_m"], leaf[i % 3]) << i;
        EXPECT_EQ(r.axes["filter.method"], "voxel_grid_pcl");
    }
    EXPECT_EQ(p.runs[4].axes["pre.ratio"], 0.5);
    EXPECT_FALSE(p.runs[0].axes.contains("pre.ratio"));
    const auto all = ids(p);
    const std::set<std::string> unique(all.begin(), all.end());
    EXPECT_EQ(unique.size(), 6u);
}

TEST(ManifestExpand, LabelsFillParamsAndMethod) {
    ojson m = with(base(), "/stages/filter", ojson::parse(R"([
        {"method": "voxel_grid_pcl", "label": "{method} @ {leaf_m} / {min_points}",
         "grid": {"leaf_m": [0.1, 0.25]}},
        {"method": "random_sample", "label": "random {ratio}", "params": {"ratio": 0.25}}
    ])"));
    m["dataset"]["label"] = "{mesh} n={points} σ={noise_sigma}";
    m["dataset"]["params"]["noise_sigma"] = 0.005;
    const pcb::Plan p = plan_of(m);
    ASSERT_EQ(p.runs.size(), 3u);
    EXPECT_EQ(p.runs[0].stages[0].label, "voxel_grid_pcl @ 0.1 / 0");
    EXPECT_EQ(p.runs[1].stages[0].label, "voxel_grid_pcl @ 0.25 / 0");
    EXPECT_EQ(p.runs[2].stages[0].label, "random 0.25");
    EXPECT_EQ(p.runs[0].axes["filter"], "voxel_grid_pcl @ 0.1 / 0");
    EXPECT_EQ(p.runs[0].dataset.label, "bunny00 n=200 σ=0.005");
    EXPECT_EQ(p.runs[0].axes["dataset"], "bunny00 n=200 σ=0.005");
}

TEST(ManifestExpand, FormatValueAndFillBraces) {
    EXPECT_EQ(pcb::format_value(ojson("abc")), "abc");
    EXPECT_EQ(pcb::format_value(ojson(0.1)), "0.1");
    EXPECT_EQ(pcb::format_value(ojson(20000)), "20000");
    EXPECT_EQ(pcb::fill_braces("GNG {neurons}n {lambda}p",
                               ojson{{"neurons", 20000}, {"lambda", 500}}, "w"),
              "GNG 20000n 500p");
    EXPECT_THROW(pcb::fill_braces("{nope}", ojson{{"a", 1}}, "w"), pcb::ManifestError);
}

// ---------------------------------------------------------------------------------------------
// Run ids.

TEST(ManifestRunId, SixteenHexCharsUniqueAndStable) {
    const pcb::Plan a = plan_of(base());
    const pcb::Plan b = plan_of(base());  // parsed again
    ASSERT_EQ(a.runs.size(), 2u);
    for (const auto& r : a.runs) EXPECT_TRUE(is_hex16(r.run_id)) << r.run_id;
    EXPECT_NE(a.runs[0].run_id, a.runs[1].run_id);
    EXPECT_EQ(ids(a), ids(b));
    EXPECT_EQ(a.runs[0].seed, b.runs[0].seed);
    EXPECT_EQ(a.runs[0].data_seed, b.runs[0].data_seed);
    // The data seed depends on the dataset item only: shared across methods.
    EXPECT_EQ(a.runs[0].data_seed, a.runs[1].data_seed);
    EXPECT_NE(a.runs[0].seed, a.runs[1].seed);
}

TEST(ManifestRunId, ChangesWithAParamOrTheSeedNotTheMetrics) {
    const auto ref = ids(plan_of(base()));
    {  // a stage param of the first entry: only that run changes
        const auto v = ids(plan_of(with(base(), "/stages/filter/0/params/leaf_m", 0.06)));
        EXPECT_NE(v[0], ref[0]);
        EXPECT_EQ(v[1], ref[1]);
    }
    {  // a dataset param: every run changes
        const auto v = ids(plan_of(with(base(), "/dataset/params/points", 201)));
        EXPECT_NE(v[0], ref[0]);
        EXPECT_NE(v[1], ref[1]);
    }
    {
        const auto v = ids(plan_of(with(base(), "/seed", ojson::parse("8"))));
        EXPECT_NE(v[0], ref[0]);
        EXPECT_NE(v[1], ref[1]);
    }
    // A metric added or removed names the same runs (the stored runs are scored again).
    EXPECT_EQ(ids(plan_of(with(base(), "/metrics",
                               ojson::parse(R"(["chamfer_l1_avg", "hausdorff", "time_s"])")))),
              ref);
    EXPECT_EQ(ids(plan_of(with(base(), "/metrics", ojson::parse(R"(["hausdorff"])")))), ref);
}

TEST(ManifestRunId, UnchangedByLabelsTablesAndKeyOrder) {
    const auto ref = ids(plan_of(base()));
    EXPECT_EQ(ids(plan_of(with(base(), "/stages/filter/0/label", "voxel {leaf_m}"))), ref);
    EXPECT_EQ(ids(plan_of(with(base(), "/dataset/label", "bunny"))), ref);
    EXPECT_EQ(ids(plan_of(with(base(), "/tables", ojson::parse(R"([
        {"title": "CD", "rows": "filter", "value": "chamfer_l1_avg"},
        {"title": "H", "rows": "filter", "cols": "dataset", "value": "hausdorff",
         "aggregate": "median", "digits": 3}
    ])")))),
              ref);
    EXPECT_EQ(ids(plan_of(with(base(), "/plots", ojson::parse(R"([
        {"type": "bar", "x": "filter", "y": "hausdorff"}
    ])")))),
              ref);
    EXPECT_EQ(ids(plan_of(with(base(), "/description", "words"))), ref);

    // Key order inside "params" does not matter.
    const auto a = ids(plan_of(with(base(), "/stages/filter/0/params",
                                    ojson::parse(R"({"leaf_m": 0.05, "min_points": 2})"))));
    const auto b = ids(plan_of(with(base(), "/stages/filter/0/params",
                                    ojson::parse(R"({"min_points": 2, "leaf_m": 0.05})"))));
    EXPECT_EQ(a, b);
    EXPECT_NE(a[0], ref[0]);
    const auto c =
        ids(plan_of(with(base(), "/dataset/params",
                         ojson::parse(R"({"gt_points": 200, "points": 200, "mesh": "bunny00"})"))));
    EXPECT_EQ(c, ref);

    // The id is of the resolved params: an explicit default, or an integer given for a real,
    // names the same run.
    EXPECT_EQ(ids(plan_of(with(base(), "/stages/filter/0/params/min_points", 0))), ref);
    EXPECT_EQ(ids(plan_of(with(base(), "/dataset/params/noise_sigma", 0))), ref);
}

// Recomputes the first run id of base() from the canonical JSON documented in identity.hpp /
// docs/design.md "Runs": sha256 of the sorted-key dump of {dataset: {generator, version, params
// (all resolved), item}, seed, stages: [{stage, method, version, params}]}, first 16 hex
// characters (the metrics are not part of it).
TEST(ManifestRunId, RecomputedFromTheCanonicalJson) {
    const pcb::Plan p = plan_of(base());
    auto& reg = pcb::Registry::get();
    json canon = json::parse(R"({
        "dataset": {"generator": "mesh_sample",
                    "params": {"mesh": "bunny00", "points": 200, "gt_points": 200,
                               "noise_sigma": 0.0, "normalize": false},
                    "item": "bunny00"},
        "seed": 7,
        "stages": [{"stage": "filter", "method": "voxel_grid_pcl",
                    "params": {"leaf_m": 0.05, "min_points": 0}}]
    })");
    canon["dataset"]["version"] = reg.dataset("mesh_sample")->version;
    canon["stages"][0]["version"] = reg.method("voxel_grid_pcl")->version;
    EXPECT_EQ(p.runs[0].run_id, pcb::sha256_hex(canon.dump()).substr(0, 16)) << canon.dump();

    canon["stages"][0] = json::parse(R"({"stage": "filter", "method": "random_sample",
                                         "params": {"points": 50, "ratio": 0.5}})");
    canon["stages"][0]["version"] = reg.method("random_sample")->version;
    EXPECT_EQ(p.runs[1].run_id, pcb::sha256_hex(canon.dump()).substr(0, 16)) << canon.dump();
}

// Golden value (Python: sha256 of json.dumps(canon, sort_keys=True, separators=(',', ':'))). If
// this changes, every stored result (results/*/runs/<run_id>.json, baselines) no longer matches
// its run id: every experiment reruns from scratch. Change the canonical form only deliberately,
// rewriting the baselines and committed reports in the same commit, and update this literal then.
TEST(ManifestRunId, GoldenValue) {
    const pcb::Plan p = plan_of(R"({
        "name": "golden",
        "seed": 1,
        "dataset": {"generator": "mesh_sample",
                    "params": {"mesh": "bunny00", "points": 200, "gt_points": 200}},
        "stages": {"filter": [{"method": "voxel_grid_pcl", "params": {"leaf_m": 0.01}}]},
        "metrics": ["chamfer_l1_avg"]
    })");
    ASSERT_EQ(p.runs.size(), 1u);
    EXPECT_EQ(p.runs[0].run_id, "c00c956d8cbb943c");
}

// ---------------------------------------------------------------------------------------------
// Validation errors: each names the file and the exact JSON pointer and says what was expected.

// Stages chain in the order cloud stages, detector, descriptor, aligners (harness/pipeline.hpp);
// a manifest that breaks the order fails at the offending entry before any run.
TEST(ManifestErrors, StagesMustChainFiltersDetectorDescriptorAligners) {
    const auto chain = [](const char* stages) {
        ojson m = base();
        m["stages"] = ojson::parse(stages);
        return m;
    };
    EXPECT_TRUE(fails_at(chain(R"({"kp": [{"method": "random"}],
                                   "filter": [{"method": "identity"}]})"),
                         "/stages/filter/0/method", {"cannot follow a detector", "order"}));
    EXPECT_TRUE(fails_at(chain(R"({"d": [{"method": "fpfh"}]})"), "/stages/d/0/method",
                         {"needs a detector stage"}));
    EXPECT_TRUE(fails_at(chain(R"({"k1": [{"method": "random"}], "k2": [{"method": "uniform"}]})"),
                         "/stages/k2/0/method", {"at most one detector"}));
    EXPECT_TRUE(fails_at(chain(R"({"kp": [{"method": "random"}], "reg": [{"method": "ransac"}],
                                   "d": [{"method": "fpfh"}]})"),
                         "/stages/d/0/method", {"cannot follow a registration"}));
    EXPECT_NO_THROW(pcb::make_plan(chain(R"({"f": [{"method": "identity"}],
        "kp": [{"method": "random"}], "d": [{"method": "fpfh"}], "reg": [{"method": "ransac"}],
        "refine": [{"method": "icp"}]})"),
                                   "m.json"));
}

TEST(ManifestErrors, UnknownMethodListsKnownMethods) {
    EXPECT_TRUE(fails_at(with(base(), "/stages/filter/1/method", "voxel_grd"),
                         "/stages/filter/1/method",
                         {"voxel_grd", "gng", "identity", "random_sample", "voxel_grid_pcl"}));
    EXPECT_TRUE(fails_at(without(base(), "/stages/filter/1/method"), "/stages/filter/1/method",
                         {"method"}));
}

TEST(ManifestErrors, LimitsAreCheckedWithTheirPointer) {
    EXPECT_TRUE(fails_at(with(base(), "/limits", ojson::parse(R"({"wall_s": -1})")),
                         "/limits/wall_s", {"expected a number > 0", "-1"}));
    EXPECT_TRUE(fails_at(with(base(), "/limits", ojson::parse(R"({"wall": 3})")), "/limits/wall",
                         {"unknown key", "wall_s, memory_mb"}));
    EXPECT_TRUE(
        fails_at(with(base(), "/stages/filter/1/limits", ojson::parse(R"({"memory_mb": "x"})")),
                 "/stages/filter/1/limits/memory_mb", {"expected a number > 0"}));
    EXPECT_TRUE(
        fails_at(with(base(), "/dataset/limits", 5), "/dataset/limits", {"expected an object"}));
    // Limits are not part of the run id.
    EXPECT_EQ(ids(plan_of(with(base(), "/limits", ojson::parse(R"({"wall_s": 9})")))),
              ids(plan_of(base())));
}

TEST(ManifestErrors, UnknownParameterListsKnownOnes) {
    EXPECT_TRUE(fails_at(with(base(), "/stages/filter/0/params/leaf", 0.1),
                         "/stages/filter/0/params/leaf", {"leaf_m", "min_points"}));
}

TEST(ManifestErrors, MistypedParameter) {
    EXPECT_TRUE(fails_at(with(base(), "/stages/filter/0/params/leaf_m", "0.1"),
                         "/stages/filter/0/params/leaf_m", {"expected real"}));
    EXPECT_TRUE(fails_at(with(base(), "/stages/filter/0/params/min_points", 0.5),
                         "/stages/filter/0/params/min_points", {"expected int", "0.5"}));
    EXPECT_TRUE(fails_at(with(base(), "/stages/filter/0/params/leaf_m", true),
                         "/stages/filter/0/params/leaf_m", {"expected real", "true"}));
    EXPECT_TRUE(fails_at(with(base(), "/stages/filter/0/params", ojson::array({1})),
                         "/stages/filter/0/params", {"expected an object"}));
}

TEST(ManifestErrors, OutOfRangeInParams) {
    EXPECT_TRUE(fails_at(with(base(), "/stages/filter/0/params/leaf_m", 0),
                         "/stages/filter/0/params/leaf_m", {"> 0"}));
    EXPECT_TRUE(fails_at(with(base(), "/stages/filter/1/params/ratio", 1.5),
                         "/stages/filter/1/params/ratio", {"(0, 1]", "1.5"}));
    EXPECT_TRUE(fails_at(with(base(), "/stages/filter/1/params/points", -1),
                         "/stages/filter/1/params/points", {">= 0"}));
}

TEST(ManifestErrors, DatasetParamsInTheDatasetsList) {
    ojson m = without(base(), "/dataset");
    m["datasets"] = ojson::parse(R"([
        {"generator": "mesh_sample", "params": {"mesh": "bunny00", "points": 200}},
        {"generator": "mesh_sample", "params": {"mesh": "teapot", "points": 200}}
    ])");
    EXPECT_TRUE(fails_at(m, "/datasets/1/params/mesh", {"one of", "bunny00", "teapot"}));
    EXPECT_NO_THROW(plan_of(with(m, "/datasets/1/params/mesh", "sphere")));
    EXPECT_TRUE(
        fails_at(with(with(m, "/datasets/1/params/mesh", "sphere"), "/datasets/0/params/points", 0),
                 "/datasets/0/params/points", {">= 1"}));
}

// An error inside the single "dataset" entry must point into "/dataset", the key the manifest
// has, not into "/datasets/0".
TEST(ManifestErrors, DatasetParamsInTheSingleDatasetEntry) {
    EXPECT_TRUE(
        fails_at(with(base(), "/dataset/params/points", 0), "/dataset/params/points", {">= 1"}));
    EXPECT_TRUE(fails_at(with(base(), "/dataset/params/noise_sigma", -0.1),
                         "/dataset/params/noise_sigma", {">= 0"}));
    EXPECT_TRUE(fails_at(with(base(), "/dataset/colour", 1), "/dataset/colour", {"unknown key"}));
}

TEST(ManifestErrors, OutOfRangeInGrid) {
    EXPECT_TRUE(fails_at(with(base(), "/stages/filter/0", ojson::parse(R"(
        {"method": "voxel_grid_pcl", "grid": {"leaf_m": [0.1, 0.2, 0, 0.3]}})")),
                         "/stages/filter/0/grid/leaf_m/2", {"> 0", "voxel_grid_pcl.leaf_m"}));
    EXPECT_TRUE(fails_at(with(base(), "/stages/filter/1", ojson::parse(R"(
        {"method": "random_sample", "grid": {"ratio": [0.5, 1.5]}})")),
                         "/stages/filter/1/grid/ratio/1", {"(0, 1]"}));
    EXPECT_TRUE(fails_at(with(base(), "/stages/filter/0", ojson::parse(R"(
        {"method": "voxel_grid_pcl", "grid": {"leaf_m": [0.1, "x"]}})")),
                         "/stages/filter/0/grid/leaf_m/1", {"expected real"}));
    EXPECT_TRUE(fails_at(with(base(), "/stages/filter/0", ojson::parse(R"(
        {"method": "voxel_grid_pcl", "grid": {"leaf": [0.1]}})")),
                         "/stages/filter/0/grid/leaf", {"'leaf'", "leaf_m, min_points"},
                         /*or_below=*/true));
}

TEST(ManifestErrors, OutOfRangeInZip) {
    EXPECT_TRUE(fails_at(with(base(), "/stages/filter/0", ojson::parse(R"(
        {"method": "voxel_grid_pcl", "zip": {"leaf_m": [0.1, -0.2], "min_points": [1, 2]}})")),
                         "/stages/filter/0/zip/leaf_m/1", {"> 0"}));
    EXPECT_TRUE(fails_at(with(base(), "/stages/filter/0", ojson::parse(R"(
        {"method": "voxel_grid_pcl", "zip": {"leaf_m": [0.1, 0.2], "min_points": [1, 2.5]}})")),
                         "/stages/filter/0/zip/min_points/1", {"expected int"}));
}

TEST(ManifestErrors, GridListEmptyOrNotAList) {
    EXPECT_TRUE(fails_at(with(base(), "/stages/filter/0", ojson::parse(R"(
        {"method": "voxel_grid_pcl", "grid": {"leaf_m": []}})")),
                         "/stages/filter/0/grid/leaf_m", {"non-empty list"}));
    EXPECT_TRUE(fails_at(with(base(), "/stages/filter/0", ojson::parse(R"(
        {"method": "voxel_grid_pcl", "grid": {"leaf_m": 0.1}})")),
                         "/stages/filter/0/grid/leaf_m", {"list"}));
    EXPECT_TRUE(fails_at(with(base(), "/stages/filter/0", ojson::parse(R"(
        {"method": "voxel_grid_pcl", "grid": [0.1, 0.2]})")),
                         "/stages/filter/0/grid", {"expected an object"}));
    EXPECT_TRUE(fails_at(with(base(), "/stages/filter/0", ojson::parse(R"(
        {"method": "voxel_grid_pcl", "zip": {"leaf_m": []}})")),
                         "/stages/filter/0/zip/leaf_m", {"non-empty list"}));
}

TEST(ManifestErrors, ZipOfUnequalLengthsPointsAtTheOffendingList) {
    EXPECT_TRUE(fails_at(with(base(), "/stages/filter/0", ojson::parse(R"(
        {"method": "voxel_grid_pcl", "zip": {"leaf_m": [0.1, 0.2, 0.3], "min_points": [1, 2]}})")),
                         "/stages/filter/0/zip/min_points", {"2", "3", "equal"}));
}

TEST(ManifestErrors, ParamSetInParamsAndGridOrZip) {
    EXPECT_TRUE(fails_at(with(base(), "/stages/filter/0", ojson::parse(R"(
        {"method": "voxel_grid_pcl", "params": {"leaf_m": 0.1}, "grid": {"leaf_m": [0.2, 0.3]}})")),
                         "/stages/filter/0/grid/leaf_m", {"leaf_m", "params"}));
    EXPECT_TRUE(fails_at(with(base(), "/stages/filter/0", ojson::parse(R"(
        {"method": "voxel_grid_pcl", "params": {"leaf_m": 0.1}, "zip": {"leaf_m": [0.2, 0.3]}})")),
                         "/stages/filter/0/zip/leaf_m", {"leaf_m", "params"}));
    EXPECT_TRUE(fails_at(with(base(), "/stages/filter/0", ojson::parse(R"(
        {"method": "voxel_grid_pcl", "zip": {"leaf_m": [0.2, 0.3]}, "grid": {"leaf_m": [0.2]}})")),
                         "/stages/filter/0/grid/leaf_m", {"leaf_m"}));
}

TEST(ManifestErrors, UnknownKeys) {
    EXPECT_TRUE(fails_at(with(base(), "/stage", 1), "/stage", {"unknown key", "stages"}));
    EXPECT_TRUE(fails_at(with(base(), "/stages/filter/0/param", ojson::object()),
                         "/stages/filter/0/param", {"unknown key", "params"}));
    EXPECT_TRUE(
        fails_at(with(base(), "/metrics/0", ojson::parse(R"({"metric": "hausdorff", "x": 1})")),
                 "/metrics/0/x", {"unknown key"}));
}

TEST(ManifestErrors, Name) {
    EXPECT_TRUE(fails_at(without(base(), "/name"), "/name", {"name"}));
    EXPECT_TRUE(fails_at(with(base(), "/name", ""), "/name"));
    EXPECT_TRUE(fails_at(with(base(), "/name", 3), "/name"));
    EXPECT_TRUE(fails_at(with(base(), "/name", "a b"), "/name", {"letters"}));
    EXPECT_TRUE(fails_at(with(base(), "/name", "../x"), "/name", {"letters"}));
    EXPECT_NO_THROW(plan_of(with(base(), "/name", "ok_name-1.2")));
}

TEST(ManifestErrors, Seed) {
    EXPECT_TRUE(fails_at(with(base(), "/seed", -1), "/seed", {"non-negative integer"}));
    EXPECT_TRUE(fails_at(with(base(), "/seed", 1.5), "/seed", {"non-negative integer"}));
    EXPECT_TRUE(fails_at(with(base(), "/seed", "7"), "/seed", {"non-negative integer"}));
    EXPECT_EQ(plan_of(without(base(), "/seed")).seed, 0u);
    EXPECT_EQ(plan_of(with(base(), "/seed", ojson::parse("18446744073709551615"))).seed,
              18446744073709551615u);
}

// make_plan takes an ojson, so a manifest may be built in code: a seed set from a C++ int (a
// signed JSON number) is still a non-negative integer.
TEST(ManifestErrors, SeedSetFromASignedIntegerIsAccepted) {
    ojson m = base();
    m["seed"] = 8;  // number_integer, not number_unsigned as ojson::parse("8") gives
    try {
        const pcb::Plan p = plan_of(m);
        EXPECT_EQ(p.seed, 8u);
        EXPECT_EQ(ids(p), ids(plan_of(with(base(), "/seed", ojson::parse("8")))));
    } catch (const pcb::ManifestError& e) {
        ADD_FAILURE() << "seed 8 (signed) rejected: " << e.what();
    }
}

// Integer parameters beyond int64: 1e19 given as a real must be rejected naming the value given
// (not a wrapped-around cast), and 2^64-1 given as an unsigned integer must not be accepted as a
// value that Params::integer() then reads as -1.
TEST(ManifestErrors, IntegerParamBeyondInt64) {
    EXPECT_TRUE(fails_at(with(base(), "/stages/filter/1/params/points", 1e19),
                         "/stages/filter/1/params/points", {"expected int", "1e+19"}));
    EXPECT_TRUE(fails_at(
        with(base(), "/stages/filter/1/params/points", ojson::parse("18446744073709551615")),
        "/stages/filter/1/params/points", {"expected int"}));
}

// A duplicate that comes from a later dataset entry, or from a later entry of the first of two
// stages, must point at that entry, not at the last stage's entry.
TEST(ManifestErrors, DuplicateRunPointsAtTheDuplicatedEntry) {
    ojson m = without(base(), "/dataset");
    m["datasets"] = ojson::parse(R"([
        {"generator": "mesh_sample", "params": {"mesh": "sphere", "points": 200}},
        {"generator": "mesh_sample", "label": "again", "params": {"points": 200, "mesh": "sphere"}}
    ])");
    EXPECT_TRUE(fails_at(m, "/datasets/1", {"same run", "/datasets/0"}));

    ojson s = base();
    s["stages"] = ojson::parse(R"({
        "pre": [{"method": "identity"}, {"method": "identity", "label": "raw"}],
        "filter": [{"method": "voxel_grid_pcl"}]
    })");
    EXPECT_TRUE(fails_at(s, "/stages/pre/1", {"same run", "/stages/pre/0"}));
}

TEST(ManifestErrors, Stages) {
    EXPECT_TRUE(fails_at(without(base(), "/stages"), "/stages", {"stage"}));
    EXPECT_TRUE(fails_at(with(base(), "/stages", ojson::object()), "/stages", {"stage"}));
    EXPECT_TRUE(fails_at(with(base(), "/stages", ojson::array()), "/stages"));
    EXPECT_TRUE(fails_at(with(base(), "/stages/filter", ojson::array()), "/stages/filter",
                         {"non-empty list"}));
    EXPECT_TRUE(fails_at(with(base(), "/stages/filter", ojson::object()), "/stages/filter",
                         {"non-empty list"}));
    EXPECT_TRUE(fails_at(with(base(), "/stages/filter/0", "identity"), "/stages/filter/0",
                         {"expected an object"}));
    EXPECT_TRUE(
        fails_at(with(base(), "/stages/dataset", ojson::parse(R"([{"method": "identity"}])")),
                 "/stages/dataset"));
    EXPECT_TRUE(fails_at(with(base(), "/stages/a.b", ojson::parse(R"([{"method": "identity"}])")),
                         "/stages/a.b"));
}

TEST(ManifestErrors, Metrics) {
    EXPECT_TRUE(fails_at(without(base(), "/metrics"), "/metrics", {"non-empty list"}));
    EXPECT_TRUE(fails_at(with(base(), "/metrics", ojson::array()), "/metrics", {"non-empty list"}));
    EXPECT_TRUE(
        fails_at(with(base(), "/metrics/1", "chamfer"), "/metrics/1",
                 {"chamfer", "chamfer_l1_avg", "hausdorff", "points_in", "points_out", "time_s"}));
    EXPECT_TRUE(fails_at(with(base(), "/metrics/1", ojson::parse(R"({"metric": "nope"})")),
                         "/metrics/1/metric", {"nope", "hausdorff"}));
    EXPECT_TRUE(fails_at(
        with(base(), "/metrics/1", ojson::parse(R"({"metric": "hausdorff", "params": {"k": 3}})")),
        "/metrics/1/params/k", {"hausdorff", "k"}));
    // The object form with no params is accepted and names the same runs.
    EXPECT_EQ(ids(plan_of(with(base(), "/metrics/1", ojson::parse(R"({"metric": "hausdorff"})")))),
              ids(plan_of(base())));
}

TEST(ManifestErrors, DatasetKeys) {
    ojson both = base();
    both["datasets"] = ojson::array({both["dataset"]});
    EXPECT_TRUE(fails_at(both, "/dataset", {"exactly one"}));
    EXPECT_TRUE(fails_at(without(base(), "/dataset"), "/dataset", {"exactly one"}));

    ojson list = without(base(), "/dataset");
    list["datasets"] = ojson::parse(R"([{"generator": "mesh_sample"}, {"generator": "kitti"}])");
    EXPECT_TRUE(fails_at(list, "/datasets/1/generator", {"kitti", "mesh_sample"}));
    EXPECT_TRUE(fails_at(with(list, "/datasets", ojson::array()), "/datasets", {"non-empty list"}));
}

// The single "dataset" form: the error must point at "/dataset/generator" (the key the manifest
// has), not "/datasets/0/generator".
TEST(ManifestErrors, UnknownGeneratorInTheSingleDatasetEntry) {
    EXPECT_TRUE(fails_at(with(base(), "/dataset/generator", "kitti"), "/dataset/generator",
                         {"kitti", "mesh_sample"}));
}

TEST(ManifestErrors, Sweep) {
    EXPECT_TRUE(fails_at(with(base(), "/sweep", ojson::parse(R"({"leaf_m": [0.1]})")),
                         "/sweep/leaf_m", {"stage.param"}));
    EXPECT_TRUE(fails_at(with(base(), "/sweep", ojson::parse(R"({"filtre.leaf_m": [0.1]})")),
                         "/sweep/filtre.leaf_m", {"filtre"}));
    EXPECT_TRUE(fails_at(with(base(), "/sweep", ojson::parse(R"({"filter.leaf_m": []})")),
                         "/sweep/filter.leaf_m", {"non-empty list"}));
    EXPECT_TRUE(fails_at(with(base(), "/sweep", ojson::parse(R"([1])")), "/sweep"));

    ojson voxels = with(base(), "/stages/filter", ojson::parse(R"([
        {"method": "voxel_grid_pcl"}, {"method": "voxel_grid_pcl", "params": {"min_points": 2}}
    ])"));
    EXPECT_TRUE(fails_at(with(voxels, "/sweep", ojson::parse(R"({"filter.leaf_m": [0.1, 0]})")),
                         "/sweep/filter.leaf_m/1", {"> 0"}));
    EXPECT_TRUE(
        fails_at(with(voxels, "/sweep", ojson::parse(R"({"dataset.noise_sigma": [0.0, -1]})")),
                 "/sweep/dataset.noise_sigma/1", {">= 0"}));
    // random_sample has no leaf_m.
    ojson mixed = with(base(), "/stages/filter/0", ojson::parse(R"({"method": "voxel_grid_pcl"})"));
    EXPECT_NO_THROW(plan_of(with(voxels, "/sweep", ojson::parse(R"({"filter.leaf_m": [0.1]})"))));
    EXPECT_TRUE(fails_at(with(mixed, "/sweep", ojson::parse(R"({"filter.leaf_m": [0.1, 0.2]})")),
                         "/sweep/filter.leaf_m", {"random_sample", "leaf_m"}, /*or_below=*/true));
    // A sweep parameter also set by the dataset entry.
    EXPECT_TRUE(fails_at(with(voxels, "/sweep", ojson::parse(R"({"dataset.points": [200, 300]})")),
                         "/sweep/dataset.points", {"/dataset"}));
    // A sweep parameter also set by an entry.
    EXPECT_TRUE(fails_at(with(voxels, "/sweep", ojson::parse(R"({"filter.min_points": [1, 3]})")),
                         "/sweep/filter.min_points", {"/stages/filter/1"}));
}

TEST(ManifestErrors, Tables) {
    auto table = [](const char* text) {
        return with(base(), "/tables", ojson::array({ojson::parse(text)}));
    };
    EXPECT_TRUE(fails_at(table(R"({"title": "t", "rows": "filtre", "value": "hausdorff"})"),
                         "/tables/0/rows", {"filtre", "filter.leaf_m"}));
    EXPECT_TRUE(fails_at(table(R"({"title": "t", "rows": ["filter", "x"], "value": "hausdorff"})"),
                         "/tables/0/rows/1", {"'x'"}));
    EXPECT_TRUE(
        fails_at(table(R"({"title": "t", "rows": "filter", "cols": "y", "value": "hausdorff"})"),
                 "/tables/0/cols", {"'y'"}));
    EXPECT_TRUE(fails_at(table(R"({"title": "t", "rows": "filter", "value": "points_out"})"),
                         "/tables/0/value", {"points_out", "chamfer_l1_avg", "hausdorff"}));
    EXPECT_TRUE(fails_at(table(R"({"title": "t", "rows": "filter", "value": "hausdorff",
                                   "aggregate": "avg"})"),
                         "/tables/0/aggregate", {"avg", "median"}));
    EXPECT_TRUE(fails_at(table(R"({"title": "t", "rows": "filter", "value": "hausdorff",
                                   "colour": "red"})"),
                         "/tables/0/colour", {"unknown key"}));
    EXPECT_TRUE(fails_at(table(R"({"title": "t", "value": "hausdorff"})"), "/tables/0/rows"));
    EXPECT_TRUE(fails_at(table(R"({"rows": "filter", "value": "hausdorff"})"), "/tables/0/title"));
    EXPECT_TRUE(fails_at(table(R"({"title": "t", "rows": "filter", "value": "hausdorff",
                                   "split": "nope"})"),
                         "/tables/0/split", {"nope"}));
    EXPECT_TRUE(fails_at(table(R"({"title": "t", "rows": "filter", "value": "hausdorff",
                                   "digits": 0})"),
                         "/tables/0/digits"));
    EXPECT_TRUE(fails_at(with(base(), "/tables", ojson::object()), "/tables", {"list"}));
}

TEST(ManifestErrors, Plots) {
    auto plot = [](const char* text) {
        return with(base(), "/plots", ojson::array({ojson::parse(text)}));
    };
    EXPECT_TRUE(fails_at(plot(R"({"type": "pie", "x": "filter", "y": "hausdorff"})"),
                         "/plots/0/type", {"line", "bar"}));
    EXPECT_TRUE(fails_at(plot(R"({"x": "noise", "y": "hausdorff"})"), "/plots/0/x", {"noise"}));
    EXPECT_TRUE(
        fails_at(plot(R"({"x": "filter", "y": "psnr"})"), "/plots/0/y", {"psnr", "hausdorff"}));
    EXPECT_TRUE(
        fails_at(plot(R"({"x": "filter", "y": "hausdorff", "series": "s"})"), "/plots/0/series"));
    EXPECT_TRUE(
        fails_at(plot(R"({"x": "filter", "y": "hausdorff", "logy": "yes"})"), "/plots/0/logy"));
    EXPECT_TRUE(
        fails_at(plot(R"({"x": "filter", "y": "hausdorff", "file": "../x"})"), "/plots/0/file"));
    EXPECT_TRUE(fails_at(plot(R"({"x": "filter", "y": "hausdorff", "size": 3})"), "/plots/0/size",
                         {"unknown key"}));
}

TEST(ManifestErrors, LabelNamingAnUnknownParam) {
    EXPECT_TRUE(fails_at(with(base(), "/stages/filter/0/label", "voxel {leaf}"),
                         "/stages/filter/0/label", {"{leaf}", "leaf_m"}));
    EXPECT_TRUE(
        fails_at(with(base(), "/stages/filter/0/label", 3), "/stages/filter/0/label", {"string"}));
}

TEST(ManifestErrors, TwoEntriesGivingTheSameRun) {
    // Identical configs; a label does not make them differ, nor does an explicit default.
    EXPECT_TRUE(fails_at(with(base(), "/stages/filter/1", ojson::parse(R"(
        {"method": "voxel_grid_pcl", "label": "other", "params": {"leaf_m": 0.05, "min_points": 0}})")),
                         "/stages/filter/1", {"same run", "/stages/filter/0"}));
    EXPECT_TRUE(fails_at(with(base(), "/stages/filter/0", ojson::parse(R"(
        {"method": "voxel_grid_pcl", "grid": {"leaf_m": [0.1, 0.1]}})")),
                         "/stages/filter/0", {"same run"}));
}

TEST(ManifestErrors, InvalidJsonFileGivesLineAndColumn) {
    namespace fs = std::filesystem;
    const fs::path dir = fs::temp_directory_path() / ("pcb_manifest_" + std::to_string(::getpid()));
    fs::create_directories(dir);
    const std::string path = (dir / "bad.json").string();
    // The error is the ',' on line 3, column 11.
    std::ofstream(path) << "{\n  \"name\": \"x\",\n  \"seed\": ,\n  \"metrics\": []\n}\n";
    try {
        pcb::load_plan(path);
        ADD_FAILURE() << "no error";
    } catch (const pcb::ManifestError& e) {
        const std::string msg = e.what();
        EXPECT_NE(msg.find(path), std::string::npos) << msg;
        EXPECT_NE(msg.find("line 3, column 11"), std::string::npos) << msg;
    } catch (const std::exception& e) {
        ADD_FAILURE() << "not a ManifestError: " << e.what();
    }
    // A valid file goes through the same validation as make_plan, naming the file.
    std::ofstream(path) << with(base(), "/stages/filter/0/params/leaf_m", 0).dump(2);
    try {
        pcb::load_plan(path);
        ADD_FAILURE() << "no error";
    } catch (const pcb::ManifestError& e) {
        EXPECT_NE(std::string(e.what()).find(path + ": /stages/filter/0/params/leaf_m: "),
                  std::string::npos)
            << e.what();
    }
    std::ofstream(path) << base().dump(2);
    EXPECT_EQ(ids(pcb::load_plan(path)), ids(plan_of(base())));
    std::error_code ec;
    fs::remove_all(dir, ec);
}

// ---------------------------------------------------------------------------------------------
// Report specs.

TEST(ManifestSpecs, PerStageTimingValueIsAccepted) {
    ojson m = base();
    m["metrics"] = ojson::parse(R"(["chamfer_l1_avg", "time_s"])");
    m["tables"] = ojson::parse(R"([
        {"title": "Filter time", "rows": "filter", "cols": "dataset", "value": "time_s.filter"},
        {"title": "Total time", "rows": ["filter", "filter.method"], "value": "time_s",
         "aggregate": "median", "split": "dataset.item", "digits": 2}
    ])");
    m["plots"] = ojson::parse(R"([
        {"type": "bar", "title": "Filter time", "x": "filter", "y": "time_s.filter", "logy": true}
    ])");
    const pcb::Plan p = plan_of(m);
    ASSERT_EQ(p.tables.size(), 2u);
    ASSERT_EQ(p.tables[0].values.size(), 1u);
    EXPECT_EQ(p.tables[0].values[0].value, "time_s.filter");
    EXPECT_EQ(p.tables[0].rows, std::vector<std::string>{"filter"});
    EXPECT_EQ(p.tables[0].cols, std::vector<std::string>{"dataset"});
    EXPECT_EQ(p.tables[0].values[0].cell, "{mean}");
    EXPECT_TRUE(p.tables[0].legacy);
    EXPECT_EQ(p.tables[1].rows, (std::vector<std::string>{"filter", "filter.method"}));
    EXPECT_EQ(p.tables[1].values[0].stats, std::vector<std::string>{"median"});
    ASSERT_TRUE(p.tables[1].split.has_value());
    EXPECT_EQ(*p.tables[1].split, "dataset.item");
    EXPECT_EQ(p.tables[1].values[0].digits, 2);
    ASSERT_EQ(p.plots.size(), 1u);
    EXPECT_EQ(p.plots[0].type, "bar");
    EXPECT_EQ(p.plots[0].y, "time_s.filter");
    EXPECT_TRUE(p.plots[0].logy);
    EXPECT_FALSE(p.plots[0].logx);
}

TEST(ManifestSpecs, QuickstartManifestPlans) {
    const pcb::Plan p =
        pcb::load_plan(std::string(PCB_SOURCE_DIR) + "/experiments/quickstart.json");
    EXPECT_EQ(p.name, "quickstart");
    EXPECT_FALSE(p.runs.empty());
}

// Every committed manifest (experiments/ and its subfolders) validates and plans at least one run.
TEST(ManifestSpecs, EveryCommittedManifestPlans) {
    size_t manifests = 0;
    for (const auto& e : std::filesystem::recursive_directory_iterator(std::string(PCB_SOURCE_DIR) +
                                                                       "/experiments")) {
        if (e.path().extension() != ".json") continue;
        SCOPED_TRACE(e.path().string());
        ++manifests;
        EXPECT_FALSE(pcb::load_plan(e.path().string()).runs.empty());
    }
    EXPECT_GE(manifests, 6u);  // quickstart, filters, and the four dataset previews
}

}  // namespace
