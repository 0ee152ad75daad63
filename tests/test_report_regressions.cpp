// Regressions found in review: stale labels after resume, malformed baselines, table titles and
// value variants checked before the sweep, table files that overwrote each other.
#include <gtest/gtest.h>

#include <filesystem>

#include "core/error.hpp"
#include "harness/collect.hpp"
#include "harness/compare.hpp"
#include "harness/tables.hpp"
#include "test_util.hpp"

namespace pcb {
namespace {

ojson manifest(const std::string& tables) {
    return ojson::parse(R"({"name": "r", "seed": 1,
      "dataset": {"generator": "mesh_sample", "params": {"points": 100, "gt_points": 100}},
      "stages": {"filter": [{"method": "identity", "label": "new label"},
                            {"method": "random_sample"}]},
      "metrics": ["chamfer_l1_avg", {"metric": "fscore", "params": {"tau": 0.01}}],
      "tables": )" + tables +
                        "}");
}

std::string error_of(const ojson& m) {
    try {
        make_plan(m, "m.json");
    } catch (const ManifestError& e) {
        return e.what();
    }
    return "no error";
}

TEST(ReportRegressions, RecordsTakeLabelsAndIndexFromThePlan) {
    const Plan plan = make_plan(manifest("[]"), "m.json");
    RunRecord stale;
    stale.run_id = plan.runs[1].run_id;
    stale.index = 0;
    stale.axes = {{"filter", "old label"}};
    const auto records = plan_records(plan, {{plan.runs[1].run_id, stale}});
    EXPECT_EQ(records[1].axes, plan.runs[1].axes);
    EXPECT_EQ(records[1].index, 1u);
}

TEST(ReportRegressions, TitleBracesAndValueVariantsAreCheckedUpFront) {
    EXPECT_NE(error_of(manifest(R"([{"title": "CD {filter.leaf}", "rows": "filter",
                                     "value": "chamfer_l1_avg"}])"))
                  .find("m.json: /tables/0/title: no axis named 'filter.leaf'"),
              std::string::npos);
    EXPECT_NE(error_of(manifest(R"([{"title": "F", "rows": "filter", "value": "fscore@0.05"}])"))
                  .find("m.json: /tables/0/value"),
              std::string::npos);
    EXPECT_EQ(error_of(manifest(R"([{"title": "F", "rows": "filter", "value": "fscore@0.01"}])")),
              "no error");
}

TEST(ReportRegressions, TableFilesNeverOverwriteEachOther) {
    const Plan plan =
        make_plan(manifest(R"([{"title": "A", "rows": "filter", "value": "chamfer_l1_avg"},
                     {"title": "A", "rows": "filter", "value": "chamfer_l1_avg"},
                     {"title": "A 2", "rows": "filter", "value": "chamfer_l1_avg"}])"),
                  "m.json");
    test::TempDir dir;
    write_tables(dir.path, build_tables(plan, plan_records(plan, {})), {"md"});
    EXPECT_EQ(test::list_files(dir.path + "/tables").size(), 3u);
}

TEST(ReportRegressions, MalformedBaselineNamesTheFile) {
    const ojson baseline = ojson::parse(
        R"({"schema": "pcbench-baseline/1", "policy": {"abs_tol": "0.1"},
            "runs": {"x": {"metrics": {"chamfer_l1_avg": 1.0}}}})");
    RunRecord record;
    record.run_id = "x";
    record.metrics.set("chamfer_l1_avg", 1.0);
    try {
        compare_to_baseline(std::vector<RunRecord>{record}, baseline, "b.json");
        FAIL() << "accepted";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("b.json: malformed baseline"), std::string::npos)
            << e.what();
    }
}

}  // namespace
}  // namespace pcb
