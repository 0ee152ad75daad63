// Pairs of views from a manifest ("pairs": gap / distance / limit): plan, validation, the
// runner's pair items, and `pcbench dataset --export` read back by the cloud_folder loader.
#include <gtest/gtest.h>

#include <fstream>

#include "core/error.hpp"
#include "core/io.hpp"
#include "harness/manifest.hpp"
#include "harness/runner.hpp"
#include "harness/store.hpp"
#include "test_util.hpp"

namespace pcb {
namespace {

ojson room_manifest(const ojson& pairs, int views = 6) {
    return ojson{{"name", "pairs"},
                 {"seed", 3},
                 {"dataset",
                  {{"generator", "room_scan"},
                   {"params", {{"views", views}, {"image_scale", 0.125}, {"step_deg", 30.0}}},
                   {"pairs", pairs}}},
                 {"stages", {{"filter", ojson::array({{{"method", "identity"}}})}}},
                 {"metrics", ojson::array({"points_out"})}};
}

void expect_manifest_error(const ojson& m, const std::string& pointer, const std::string& what) {
    try {
        make_plan(m, "m.json");
        FAIL() << "no error for " << m.dump();
    } catch (const ManifestError& e) {
        const std::string msg = e.what();
        EXPECT_NE(msg.find("m.json: " + pointer + ":"), std::string::npos) << msg;
        EXPECT_NE(msg.find(what), std::string::npos) << msg;
    }
}

TEST(Pairs, GapPairsConsecutiveViews) {
    const Plan plan = make_plan(room_manifest({{"gap", 2}}), "m.json");
    ASSERT_EQ(plan.runs.size(), 4u);  // (0,2) (1,3) (2,4) (3,5)
    EXPECT_EQ(plan.runs[0].axes["dataset.item"], "view_000+view_002");
    EXPECT_EQ(plan.runs[3].axes["dataset.item"], "view_003+view_005");
    // A view has one data seed whichever pair it is in: B of (0,2) is A of (2,4).
    EXPECT_EQ(plan.runs[0].data_seed_b, plan.runs[2].data_seed);
    EXPECT_NE(plan.runs[0].data_seed, plan.runs[0].data_seed_b);
    // The same view alone has that seed too.
    ojson single = room_manifest({{"gap", 1}});
    single["dataset"].erase("pairs");
    const Plan views = make_plan(single, "m.json");
    EXPECT_EQ(views.runs[2].data_seed, plan.runs[2].data_seed);
    EXPECT_NE(views.runs[0].run_id, plan.runs[0].run_id);
}

TEST(Pairs, DistanceAndLimit) {
    // Views on a circle of radius 0.3 m, 30 degrees apart: chord = 2 r sin(k·15°).
    const double r = 0.3, c1 = 2 * r * std::sin(M_PI / 12), c2 = 2 * r * std::sin(M_PI / 6);
    const Plan near = make_plan(room_manifest({{"max_distance_m", (c1 + c2) / 2}}), "m.json");
    EXPECT_EQ(near.runs.size(), 5u);  // neighbours only
    const Plan ring = make_plan(
        room_manifest({{"max_distance_m", 10.0}, {"min_distance_m", (c1 + c2) / 2}}), "m.json");
    EXPECT_EQ(ring.runs.size(), 15u - 5u);  // every pair but the neighbours
    const Plan limited =
        make_plan(room_manifest({{"max_distance_m", 10.0}, {"limit", 4}}), "m.json");
    ASSERT_EQ(limited.runs.size(), 4u);
    EXPECT_EQ(limited.runs[0].axes["dataset.item"], "view_000+view_001");
}

TEST(Pairs, InvalidSpecsNameThePointer) {
    expect_manifest_error(room_manifest({{"gap", 0}}), "/dataset/pairs/gap", "integer >= 1");
    expect_manifest_error(room_manifest({{"gap", 1}, {"max_distance_m", 2}}), "/dataset/pairs",
                          "exactly one of");
    expect_manifest_error(room_manifest(ojson::object()), "/dataset/pairs", "exactly one of");
    expect_manifest_error(room_manifest({{"gap", 1}, {"every", 2}}), "/dataset/pairs/every",
                          "unknown key");
    expect_manifest_error(room_manifest({{"min_distance_m", 1}}), "/dataset/pairs/min_distance_m",
                          "max_distance_m");
    expect_manifest_error(room_manifest({{"gap", 9}}), "/dataset/pairs", "gives no pairs");
    ojson not_seq = room_manifest({{"gap", 1}});
    not_seq["dataset"]["generator"] = "mesh_sample";
    not_seq["dataset"]["params"] = ojson::object();
    expect_manifest_error(not_seq, "/dataset/pairs", "not a sequence");
}

TEST(Pairs, RunnerGivesBothViewsToTheStagesAndTheMetrics) {
    test::TempDir dir;
    const Plan plan = make_plan(room_manifest({{"gap", 1}}, 3), "m.json");
    RunOptions opt;
    opt.out_dir = dir.file("out");
    opt.jobs = 2;
    opt.progress = false;
    const RunSummary s = run_plan(plan, opt);
    ASSERT_EQ(s.ok, 2u);
    const auto records = load_records(opt.out_dir);
    const RunRecord& a = records.at(plan.runs[0].run_id);
    const RunRecord& b = records.at(plan.runs[1].run_id);
    EXPECT_GT(a.counts.at("points_in_b"), 1000u);
    // View 1 is B of the first pair and A of the second: the same cloud.
    EXPECT_EQ(a.counts.at("points_in_b"), b.counts.at("points_in"));
    EXPECT_EQ(a.counts.at("points_out_b"), a.counts.at("points_in_b"));  // identity
    EXPECT_EQ(a.data_seed_b, b.data_seed);
}

TEST(Pairs, WiringExportReadsBackThroughCloudFolder) {
    test::TempDir dir;
    const std::string manifest = dir.file("m.json");
    std::ofstream(manifest) << room_manifest({{"gap", 1}}, 3).dump();
    const auto r = test::run_command({PCB_CLI, "dataset", manifest, "--export", dir.file("exp")});
    ASSERT_EQ(r.status, 0) << r.output;
    const std::string folder = dir.file("exp/0_room_scan");
    // pairs.txt: "A B <T_ab>" consistent with poses.txt.
    std::ifstream pairs(folder + "/pairs.txt");
    std::string a, b;
    std::vector<double> t(12);
    ASSERT_TRUE(pairs >> a >> b);
    for (auto& x : t) pairs >> x;
    EXPECT_EQ(a, "view_000");
    EXPECT_EQ(b, "view_001");
    const DatasetInfo* loader = Registry::get().dataset("cloud_folder");
    ASSERT_NE(loader, nullptr);
    const Params p = resolve_params(
        loader->params, json{{"root", folder}, {"pattern", "view_00?.ply"}, {"poses", "poses.txt"}},
        "test");
    const auto ids = loader->items(p);
    ASSERT_EQ(ids.size(), 3u);
    const auto poses = loader->poses(p);
    const DatasetInfo* room = Registry::get().dataset("room_scan");
    const Plan plan = make_plan(room_manifest({{"gap", 1}}, 3), "m.json");
    const auto expected = room->poses(plan.runs[0].dataset.params);
    Pose T_ab = Pose::Identity();
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 4; ++j) T_ab.matrix()(i, j) = t[4 * i + j];
    EXPECT_TRUE(T_ab.isApprox(expected[0].inverse() * expected[1], 1e-12));
    for (size_t i = 0; i < 3; ++i) EXPECT_TRUE(poses[i].isApprox(expected[i], 1e-12)) << i;
    // The exported cloud is the one the runner sees.
    const DatasetItem back = loader->make(p, ids[1], 0);
    const DatasetItem made =
        room->make(plan.runs[0].dataset.params, "view_001", plan.runs[0].data_seed_b);
    EXPECT_EQ(back.input.points, made.input.points);
    EXPECT_EQ(back.input.colors, made.input.colors);
}

}  // namespace
}  // namespace pcb
