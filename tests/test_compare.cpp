// CI gate (harness/compare) and result store (harness/store) over records fabricated by hand
// for an inline manifest. Tables and runs.csv: tests/test_report.cpp.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>

#include "core/error.hpp"
#include "core/registry.hpp"
#include "harness/compare.hpp"
#include "harness/manifest.hpp"
#include "harness/store.hpp"
#include "test_util.hpp"

namespace {

using pcb::ojson;
namespace fs = std::filesystem;

std::map<std::string, double> test_higher_compute(const pcb::MetricInput&, const pcb::Params&) {
    return {{"test_higher_metric", 0.5}};
}

// No registered metric is higher-is-better yet: a test-only one.
PCB_REGISTER_METRIC("test_higher_metric", test_higher_compute, 1,
                    "test only: a value where higher is better", pcb::params(),
                    pcb::output("test_higher_metric", pcb::Direction::higher, "", "test only"));

// 2 noise values x 2 filters = 4 runs.
pcb::Plan compare_plan() {
    return pcb::make_plan(ojson::parse(R"({
      "name": "compare_test", "seed": 5,
      "dataset": {"generator": "mesh_sample", "label": "noise {noise_sigma}",
                  "params": {"mesh": "bunny00", "points": 40, "gt_points": 40},
                  "grid": {"noise_sigma": [0.0, 0.01]}},
      "stages": {"filter": [{"method": "identity", "label": "raw"},
                            {"method": "random_sample", "params": {"ratio": 0.5},
                             "label": "half"}]},
      "metrics": ["chamfer_l1_avg", "hausdorff", "points_out", "time_s", "test_higher_metric"]
    })"),
                          "m.json");
}

pcb::RunRecord make_record(const pcb::Plan& plan, const pcb::Run& run) {
    const double i = static_cast<double>(run.index);
    pcb::RunRecord r;
    r.run_id = run.run_id;
    r.experiment = plan.name;
    r.index = run.index;
    r.axes = run.axes;
    r.metrics.set("chamfer_l1_avg", 1.0 + i);  // 1, 2, 3, 4
    r.metrics.set("hausdorff", 2.0 + i);
    r.metrics.set("points_out", run.index % 2 ? 20.0 : 40.0);
    r.metrics.set("time_s", 0.01 * (i + 1));
    r.metrics.set("time_s.filter", 0.01 * (i + 1));
    r.metrics.set("test_higher_metric", 0.8);
    r.timings_s.set("filter", 0.01 * (i + 1));
    r.counts.set("points_in", 40);
    r.counts.set("points_out", run.index % 2 ? 20 : 40);
    r.seed = run.seed;
    r.data_seed = run.data_seed;
    return r;
}

class CompareTest : public ::testing::Test {
protected:
    pcb::Plan plan = compare_plan();
    std::vector<pcb::RunRecord> base_records = records();
    ojson baseline = pcb::make_baseline(plan, base_records);
    std::vector<pcb::RunRecord> cur = records();

    std::vector<pcb::RunRecord> records() const {
        std::vector<pcb::RunRecord> out;
        for (const auto& run : plan.runs) out.push_back(make_record(plan, run));
        return out;
    }
    std::string id(size_t i) const { return plan.runs[i].run_id; }
    pcb::CompareResult compare() const { return pcb::compare_to_baseline(cur, baseline, "b.json"); }
    bool md_has(const pcb::CompareResult& r, const std::string& s) const {
        return r.markdown.find(s) != std::string::npos;
    }
};

TEST_F(CompareTest, RewritingABaselineKeepsItsPolicy) {
    ojson policy = baseline["policy"];
    policy["metrics"]["chamfer_l1_avg"] = {{"abs_tol", 0.5}, {"rel_tol", 0}};
    policy["note"] = "hand-set";
    const ojson b = pcb::make_baseline(plan, base_records, &policy);
    EXPECT_EQ(b["policy"], policy);
    EXPECT_EQ(b["runs"], baseline["runs"]);  // the runs are made as without a policy
}

TEST_F(CompareTest, BaselineIgnoresTimingAndSkipsFailedRuns) {
    ASSERT_NE(pcb::Registry::get().metric("test_higher_metric"), nullptr);
    ASSERT_EQ(plan.runs.size(), 4u);
    base_records[1].status = "failed";
    const ojson b = pcb::make_baseline(plan, base_records);
    EXPECT_EQ(b["schema"], pcb::kBaselineSchema);
    EXPECT_EQ(b["experiment"], "compare_test");
    EXPECT_EQ(b["policy"]["abs_tol"], 1e-9);
    EXPECT_EQ(b["policy"]["rel_tol"], 1e-6);
    EXPECT_EQ(b["policy"]["ignore"], ojson::parse(R"(["time_s", "time_s.*"])"));
    ASSERT_EQ(b["runs"].size(), 3u);
    EXPECT_FALSE(b["runs"].contains(id(1)));
    EXPECT_EQ(b["runs"][id(0)]["label"], "noise 0.0 / bunny00 / raw");
    for (size_t i : {0, 2, 3}) {
        const ojson& m = b["runs"][id(i)]["metrics"];
        ojson expect;
        expect["chamfer_l1_avg"] = 1.0 + static_cast<double>(i);
        expect["hausdorff"] = 2.0 + static_cast<double>(i);
        expect["points_out"] = i % 2 ? 20.0 : 40.0;
        expect["test_higher_metric"] = 0.8;
        EXPECT_EQ(m, expect) << m.dump();
        EXPECT_FALSE(m.contains("time_s"));
        EXPECT_FALSE(m.contains("time_s.filter"));
    }
}

TEST_F(CompareTest, WiringIdenticalRecordsPass) {
    const auto r = compare();
    EXPECT_EQ(r.regressions, 0u);
    EXPECT_EQ(r.checked, 16u);  // 4 runs x 4 values
    EXPECT_EQ(r.improvements, 0u);
    EXPECT_EQ(r.missing, 0u);
    EXPECT_EQ(r.new_runs, 0u);
    EXPECT_TRUE(md_has(r, "**OK**")) << r.markdown;
}

TEST_F(CompareTest, LowerIsBetterWorsenedPastTolerance) {
    cur[2].metrics.set("chamfer_l1_avg", 3.001);  // tolerance 3e-6
    const auto r = compare();
    EXPECT_EQ(r.regressions, 1u);
    EXPECT_EQ(r.improvements, 0u);
    EXPECT_TRUE(md_has(r, "**REGRESSION**")) << r.markdown;
    EXPECT_TRUE(
        md_has(r, "| " + id(2) + " | noise 0.01 / bunny00 / raw | chamfer_l1_avg | 3.0 | 3.001 |"))
        << r.markdown;
}

TEST_F(CompareTest, WorsenedWithinTolerance) {
    cur[2].metrics.set("chamfer_l1_avg", 3.0 + 2e-6);  // default rel_tol: 3e-6
    EXPECT_EQ(compare().regressions, 0u);

    baseline["policy"]["abs_tol"] = 0.01;
    baseline["policy"]["rel_tol"] = 0.0;
    cur[2].metrics.set("chamfer_l1_avg", 3.005);
    EXPECT_EQ(compare().regressions, 0u);
    cur[2].metrics.set("chamfer_l1_avg", 3.02);
    EXPECT_EQ(compare().regressions, 1u);

    baseline["policy"]["abs_tol"] = 0.0;
    baseline["policy"]["rel_tol"] = 0.1;  // 0.3 at 3.0
    cur[2].metrics.set("chamfer_l1_avg", 3.25);
    EXPECT_EQ(compare().regressions, 0u);
    cur[2].metrics.set("chamfer_l1_avg", 3.35);
    EXPECT_EQ(compare().regressions, 1u);
}

TEST_F(CompareTest, PerMetricToleranceOverride) {
    baseline["policy"]["metrics"]["hausdorff"] = {{"abs_tol", 0.5}};
    cur[0].metrics.set("hausdorff", 2.4);  // within the override
    EXPECT_EQ(compare().regressions, 0u);
    cur[0].metrics.set("chamfer_l1_avg", 1.4);  // the default tolerance still applies here
    auto r = compare();
    EXPECT_EQ(r.regressions, 1u);
    EXPECT_TRUE(md_has(r, "chamfer_l1_avg")) << r.markdown;
    EXPECT_FALSE(md_has(r, "| hausdorff |")) << r.markdown;
    cur[0].metrics.set("chamfer_l1_avg", 1.0);
    baseline["policy"]["metrics"]["hausdorff"] = {{"rel_tol", 0.1}};  // 0.2 at 2.0
    cur[0].metrics.set("hausdorff", 2.15);
    EXPECT_EQ(compare().regressions, 0u);
    cur[0].metrics.set("hausdorff", 2.25);
    EXPECT_EQ(compare().regressions, 1u);
}

TEST_F(CompareTest, ImprovedIsNotARegression) {
    cur[3].metrics.set("chamfer_l1_avg", 3.5);
    const auto r = compare();
    EXPECT_EQ(r.regressions, 0u);
    EXPECT_EQ(r.improvements, 1u);
    EXPECT_TRUE(md_has(r, "**OK**")) << r.markdown;
    EXPECT_TRUE(md_has(r, id(3))) << r.markdown;
}

TEST_F(CompareTest, HigherIsBetterDirection) {
    const pcb::MetricOutput* out = pcb::Registry::get().output_for("test_higher_metric");
    ASSERT_NE(out, nullptr);
    EXPECT_EQ(out->direction, pcb::Direction::higher);
    cur[1].metrics.set("test_higher_metric", 0.7);
    auto r = compare();
    EXPECT_EQ(r.regressions, 1u);
    EXPECT_TRUE(md_has(r, "test_higher_metric")) << r.markdown;
    EXPECT_TRUE(md_has(r, "higher is better")) << r.markdown;
    cur[1].metrics.set("test_higher_metric", 0.9);
    r = compare();
    EXPECT_EQ(r.regressions, 0u);
    EXPECT_EQ(r.improvements, 1u);
}

TEST_F(CompareTest, DirectionNoneRegressesOnAnyChange) {
    cur[0].metrics.set("points_out", 41.0);
    auto r = compare();
    EXPECT_EQ(r.regressions, 1u);
    EXPECT_TRUE(md_has(r, "points_out")) << r.markdown;
    cur[0].metrics.set("points_out", 39.0);
    r = compare();
    EXPECT_EQ(r.regressions, 1u);
    EXPECT_EQ(r.improvements, 0u);
}

TEST_F(CompareTest, MissingOrFailedRunRegresses) {
    cur.erase(cur.begin() + 1);
    auto r = compare();
    EXPECT_EQ(r.regressions, 1u);
    EXPECT_EQ(r.missing, 1u);
    EXPECT_TRUE(md_has(r, id(1))) << r.markdown;
    EXPECT_TRUE(md_has(r, "run missing")) << r.markdown;

    cur = records();
    cur[3].status = "failed";
    r = compare();
    EXPECT_EQ(r.regressions, 1u);
    EXPECT_TRUE(md_has(r, "| " + id(3) + " |")) << r.markdown;
    EXPECT_TRUE(md_has(r, "run failed")) << r.markdown;
}

TEST_F(CompareTest, MissingValueRegresses) {
    cur[2].metrics.erase_if_name([](const std::string& n) { return n == "hausdorff"; });
    const auto r = compare();
    EXPECT_EQ(r.regressions, 1u);
    EXPECT_EQ(r.missing, 1u);
    EXPECT_TRUE(md_has(r, "| hausdorff | 4.0 | — | value missing |")) << r.markdown;
}

TEST_F(CompareTest, RunNotInBaselineIsCountedNotFailed) {
    baseline["runs"].erase(id(0));
    const auto r = compare();
    EXPECT_EQ(r.regressions, 0u);
    EXPECT_EQ(r.new_runs, 1u);
    EXPECT_EQ(r.checked, 12u);
}

TEST_F(CompareTest, TimingChangesAreIgnored) {
    for (auto& rec : cur) {
        rec.metrics.set("time_s", 1000.0);
        rec.metrics.set("time_s.filter", 1000.0);
    }
    EXPECT_EQ(compare().regressions, 0u);
    // Even when a hand-edited baseline holds them, the ignore list wins.
    baseline["runs"][id(0)]["metrics"]["time_s"] = 0.01;
    baseline["runs"][id(0)]["metrics"]["time_s.filter"] = 0.01;
    const auto r = compare();
    EXPECT_EQ(r.regressions, 0u);
    EXPECT_EQ(r.checked, 16u);
}

TEST_F(CompareTest, WrongSchemaThrows) {
    for (const char* text : {R"({"schema": "pcbench-baseline/2", "runs": {}})", R"({"runs": {}})",
                             R"({"schema": "pcbench-baseline/1"})", R"([1])"})
        EXPECT_THROW(pcb::compare_to_baseline(cur, ojson::parse(text), "b.json"), pcb::Error)
            << text;
}

TEST_F(CompareTest, NonStringSchemaThrowsPcbError) {
    EXPECT_THROW(
        pcb::compare_to_baseline(cur, ojson::parse(R"({"schema": 1, "runs": {}})"), "b.json"),
        pcb::Error);
}

// --- store ---

using pcb::test::TempDir;
using pcb::test::write_text;

class StoreTest : public ::testing::Test {
protected:
    TempDir dir;
    pcb::Plan plan = compare_plan();
    std::string out() const { return dir.path; }
    pcb::RunRecord rec(size_t i) const {
        pcb::RunRecord r = make_record(plan, plan.runs[i]);
        r.metrics.set("chamfer_l1_avg", 0.1 + 0.2);  // needs all 17 digits to round-trip
        return r;
    }
};

TEST_F(StoreTest, WriteLoadRoundTrip) {
    EXPECT_TRUE(pcb::load_records(out()).empty());  // no runs folder yet
    pcb::write_record(out(), rec(0));
    pcb::write_record(out(), rec(3));
    EXPECT_TRUE(fs::exists(pcb::record_path(out(), plan.runs[0].run_id)));
    EXPECT_EQ(pcb::record_path(out(), "abc"), (fs::path(dir.path) / "runs" / "abc.json").string());
    const auto loaded = pcb::load_records(out());
    ASSERT_EQ(loaded.size(), 2u);
    EXPECT_EQ(to_json(loaded.at(plan.runs[0].run_id)), to_json(rec(0)));
    EXPECT_EQ(to_json(loaded.at(plan.runs[3].run_id)), to_json(rec(3)));
}

TEST_F(StoreTest, TempAndCorruptFilesIgnored) {
    pcb::write_record(out(), rec(1));
    const std::string id = plan.runs[1].run_id;
    const fs::path runs = pcb::runs_dir(out());
    const fs::path temp = runs / (plan.runs[2].run_id + ".json.tmp-123-0");
    write_text(temp, to_json(rec(2)).dump());
    write_text(runs / (plan.runs[3].run_id + ".json"), "{\"run_id\": \"" + id + "\", trunc");
    write_text(runs / "notes.txt", "not a record");
    auto loaded = pcb::load_records(out());
    ASSERT_EQ(loaded.size(), 1u);
    EXPECT_EQ(loaded.count(id), 1u);
    EXPECT_TRUE(fs::exists(temp));  // left alone without clean_temp
    loaded = pcb::load_records(out(), true);
    EXPECT_TRUE(fs::exists(temp));  // young: maybe another process's write in flight
    fs::last_write_time(temp, fs::file_time_type::clock::now() - std::chrono::minutes(11));
    loaded = pcb::load_records(out(), true);
    EXPECT_EQ(loaded.size(), 1u);
    EXPECT_FALSE(fs::exists(temp));  // old: left by a killed writer
    EXPECT_TRUE(fs::exists(runs / "notes.txt"));
}

TEST_F(StoreTest, RunIdMustMatchFileName) {
    const fs::path runs = pcb::runs_dir(out());
    fs::create_directories(runs);
    write_text(runs / (plan.runs[1].run_id + ".json"), to_json(rec(0)).dump(2));
    write_text(runs / "norunid.json", R"({"status": "ok"})");
    EXPECT_TRUE(pcb::load_records(out()).empty());
}

}  // namespace
