// The `pooled` table aggregate: a cell's value over all points of all its runs, from the
// sufficient statistics the metrics record (docs/metrics.md "Aggregation over several shapes").
#include <gtest/gtest.h>

#include "core/error.hpp"
#include "harness/manifest.hpp"
#include "harness/tables.hpp"

namespace pcb {
namespace {

ojson manifest(const std::string& aggregate, const std::string& value) {
    return ojson::parse(R"({"name": "pooled", "seed": 1,
      "dataset": {"generator": "mesh_sample", "params": {"points": 100, "gt_points": 100},
                  "grid": {"mesh": ["cow", "camel"]}},
      "stages": {"filter": [{"method": "identity"}]},
      "metrics": ["chamfer_l1_avg", "hausdorff"],
      "tables": [{"title": "t", "rows": "filter", "value": ")" +
                        value + R"(", "aggregate": ")" + aggregate + R"("}]})");
}

TEST(ReportPooled, CellPoolsTheRunsStatistics) {
    const Plan plan = make_plan(manifest("pooled", "chamfer_l1_avg"), "m.json");
    ASSERT_EQ(plan.runs.size(), 2u);
    // Run 1: 10 output points at mean 0.1 from G, 40 ground-truth points at mean 0.3.
    // Run 2: 30 output points at mean 0.5, 10 ground-truth points at mean 0.1.
    const double stats[2][4] = {{1.0, 10, 12.0, 40}, {15.0, 30, 1.0, 10}};
    std::vector<RunRecord> records;
    for (size_t i = 0; i < 2; ++i) {
        RunRecord r;
        r.run_id = plan.runs[i].run_id;
        r.axes = plan.runs[i].axes;
        const double mean_p = stats[i][0] / stats[i][1], mean_g = stats[i][2] / stats[i][3];
        r.metrics.set("chamfer_l1_avg", 0.5 * (mean_p + mean_g));
        r.pool_stats["chamfer_l1_avg"] = {{"sum_p", stats[i][0]},
                                          {"n_p", stats[i][1]},
                                          {"sum_g", stats[i][2]},
                                          {"n_g", stats[i][3]}};
        records.push_back(r);
    }
    const auto tables = build_tables(plan, records);
    ASSERT_EQ(tables.size(), 1u);
    const double pooled = cell_number(tables[0].cells[0][0], plan.tables[0].values[0]);
    EXPECT_DOUBLE_EQ(pooled, 0.5 * (16.0 / 40.0 + 13.0 / 50.0));
    // ... which is not the mean of the per-run values.
    const double per_run_mean = 0.5 * (0.5 * (0.1 + 0.3) + 0.5 * (0.5 + 0.1));
    EXPECT_GT(std::fabs(pooled - per_run_mean), 1e-3);
}

TEST(ReportPooled, OnlyForValuesWithAPooledForm) {
    try {
        make_plan(manifest("pooled", "hausdorff"), "m.json");
        FAIL() << "accepted";
    } catch (const ManifestError& e) {
        EXPECT_NE(std::string(e.what()).find("m.json: /tables/0/aggregate"), std::string::npos)
            << e.what();
    }
}

}  // namespace
}  // namespace pcb
