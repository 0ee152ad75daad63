// External methods through the manifest and the runner: a script's own parameters (extras via
// extra_params) are grid/sweep axes and enter the run id; a failed external run's record keeps
// `process` (command, exit status, stdout, stderr), a timeout gets status "timeout", and both
// are rerun on resume like any run that is not ok.
#include <gtest/gtest.h>

#include <set>

#include "harness/manifest.hpp"
#include "harness/runner.hpp"
#include "harness/store.hpp"
#include "test_util.hpp"

namespace pcb {
namespace {

using test::TempDir;

using test::py;

// `stages` is the JSON of the manifest's stages object; the dataset is a 400-point bunny.
std::string manifest(const std::string& stages, const std::string& extra = "") {
    return R"({"name": "external", "seed": 2,
      "dataset": {"generator": "mesh_sample",
                  "params": {"mesh": "bunny00", "points": 400, "gt_points": 400}},
      "stages": )" +
           stages + extra + R"(, "metrics": ["points_out"]})";
}

Plan plan_of(const TempDir& dir, const std::string& text) {
    test::write_text(dir.file("m.json"), text);
    return load_plan(dir.file("m.json"));
}

RunOptions options(const TempDir& dir) {
    RunOptions opt;
    opt.out_dir = dir.file("out");
    opt.jobs = 2;
    opt.progress = false;
    return opt;
}

TEST(ExternalRunner, ScriptParametersAreAxesAndEnterTheRunId) {
    TempDir dir;
    const std::string detector = R"({"detector": [{"method": "external_detector",
        "params": {"command": ")" +
                                 py("top_z.py") +
                                 R"( {input} {output} {mode} {count}", "mode": "indices"},
        "grid": {"count": [5, 9]}}]})";
    const Plan plan = plan_of(dir, manifest(detector));
    ASSERT_EQ(plan.runs.size(), 2u);
    EXPECT_NE(plan.runs[0].run_id, plan.runs[1].run_id);
    EXPECT_EQ(plan.runs[0].axes["detector.count"], 5);
    EXPECT_EQ(plan.runs[1].axes["detector.mode"], "indices");
    const RunSummary s = run_plan(plan, options(dir));
    EXPECT_EQ(s.ok, 2u);
    for (const auto& [id, r] : load_records(options(dir).out_dir)) {
        ASSERT_EQ(r.status, "ok") << r.error.value_or("");
        EXPECT_EQ(r.counts.at("keypoints_detected.detector"), r.axes["detector.count"]);
    }
    // A top-level sweep over the script's parameter works the same way.
    const Plan swept = plan_of(
        dir, manifest(R"({"detector": [{"method": "external_detector", "params": {"command": ")" +
                          py("top_z.py") + R"( {input} {output} indices {count}"}}]})",
                      R"(, "sweep": {"detector.count": [3, 4, 5]})"));
    EXPECT_EQ(swept.runs.size(), 3u);
}

TEST(ExternalRunner, FailedAndTimedOutRunsKeepTheProcessAndAreRerun) {
    TempDir dir;
    const std::string cmd = py("misbehave.py");
    const std::string filters = R"({"filter": [
        {"method": "external_filter", "label": "ok", "params": {"command": ")" +
                                py("every_second.py") +
                                R"( {input} {output}", "output_format": "ply"}},
        {"method": "external_filter", "label": "fails", "params": {"command": ")" +
                                cmd + R"( fail {input} {output}"}},
        {"method": "external_filter", "label": "hangs", "params": {"command": ")" +
                                cmd + R"( hang {input} {output} {output}.pid", "timeout_s": 1}}]})";
    const Plan plan = plan_of(dir, manifest(filters));
    ASSERT_EQ(plan.runs.size(), 3u);
    RunSummary s = run_plan(plan, options(dir));
    EXPECT_EQ(s.ok, 1u);
    EXPECT_EQ(s.failed, 2u);
    std::set<std::string> seen;
    for (const auto& [id, r] : load_records(options(dir).out_dir)) {
        const std::string label = r.axes["filter"];
        seen.insert(label);
        if (label == "ok") {
            EXPECT_EQ(r.status, "ok") << r.error.value_or("");
            EXPECT_EQ(r.counts.at("points_out"), 200);
            EXPECT_FALSE(!r.process.is_null());
            continue;
        }
        ASSERT_TRUE(!r.process.is_null()) << to_json(r).dump(2);
        const ojson& p = r.process;
        EXPECT_NE(p["command"].get<std::string>().find("misbehave.py"), std::string::npos);
        if (label == "fails") {
            EXPECT_EQ(r.status, "failed");
            EXPECT_EQ(r.error.value_or("").rfind(
                          "stage 'filter' (external_filter): external_filter: command exited "
                          "with status 3",
                          0),
                      0u)
                << r.error.value_or("");
            EXPECT_EQ(p["exit_status"], 3);
            EXPECT_EQ(p["timed_out"], false);
            EXPECT_EQ(p["stdout"], "starting the detector\n");
            EXPECT_NE(p["stderr"].get<std::string>().find("boom: cannot open weights.pth"),
                      std::string::npos);
        } else {
            EXPECT_EQ(r.status, "timeout");
            EXPECT_EQ(p["timed_out"], true);
            EXPECT_EQ(p["signal"], 9);
            EXPECT_NE(r.error.value_or("").find("timed out after 1 s (timeout_s)"),
                      std::string::npos);
        }
    }
    EXPECT_EQ(seen.size(), 3u);
    s = run_plan(plan, options(dir));  // resume: the ok run is kept, the other two run again
    EXPECT_EQ(s.skipped, 1u);
    EXPECT_EQ(s.failed, 2u);
}

}  // namespace
}  // namespace pcb
