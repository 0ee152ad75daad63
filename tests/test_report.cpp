// Report side of the harness: aggregates, tables (Markdown, CSV, LaTeX), write_tables and
// runs.csv, over records fabricated by hand for an inline manifest so every cell is known.
// compare and the result store: tests/test_compare.cpp.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "core/error.hpp"
#include "core/fs.hpp"
#include "harness/collect.hpp"
#include "harness/manifest.hpp"
#include "harness/plots.hpp"
#include "harness/tables.hpp"
#include "test_util.hpp"

namespace {

using pcb::ojson;
namespace fs = std::filesystem;

// 2 noise values x 3 filters = 6 runs; plan order: noise slowest, then raw, random 0.5, 0.25.
const char* kManifest = R"({
  "name": "report_test", "seed": 3,
  "dataset": {"generator": "mesh_sample", "label": "noise {noise_sigma}, bunny",
              "params": {"mesh": "bunny00", "points": 50, "gt_points": 50},
              "grid": {"noise_sigma": [0.0, 0.01]}},
  "stages": {"filter": [{"method": "identity", "label": "raw_in 100% & more"},
                        {"method": "random_sample", "grid": {"ratio": [0.5, 0.25]},
                         "label": "random {ratio}"}]},
  "metrics": ["chamfer_l1_avg", "hausdorff", "points_out", "time_s"],
  "tables": [
    {"title": "Chamfer, by noise and \"method\"", "rows": "dataset.noise_sigma",
     "cols": "filter.method", "value": "chamfer_l1_avg", "digits": 3},
    {"title": "Chamfer by filter", "rows": "filter", "value": "chamfer_l1_avg",
     "aggregate": "median"},
    {"title": "Hausdorff", "rows": "filter", "cols": "dataset.noise_sigma", "value": "hausdorff"},
    {"title": "Points kept at σ={dataset.noise_sigma}", "rows": "filter", "value": "points_out",
     "aggregate": "max", "split": "dataset.noise_sigma"},
    {"title": "Runs", "rows": ["dataset.noise_sigma", "filter.method"], "value": "points_out",
     "aggregate": "count"}
  ]
})";

// Per run (plan order): chamfer, hausdorff (NaN = not reported), points_out. Run 4 failed (its
// partial metrics must be left out of every cell).
const double kNan = std::numeric_limits<double>::quiet_NaN();
const double kChamfer[] = {2.0, 0.1234, 0.2345, 12345.678, 100.0, 1.0 / 3.0};
const double kHausdorff[] = {0.5, kNan, 0.75, 1.25, 9.0, 1.5};
const double kPointsOut[] = {50, 25, 12, 50, 25, 13};
const size_t kFailed = 4;

pcb::Plan report_plan() { return pcb::make_plan(ojson::parse(kManifest), "m.json"); }

pcb::RunRecord make_record(const pcb::Plan& plan, const pcb::Run& run) {
    const size_t i = run.index;
    pcb::RunRecord r;
    r.run_id = run.run_id;
    r.experiment = plan.name;
    r.index = run.index;
    if (i == kFailed) r.fail("failed", "stage 'filter': bad \"ratio\", really");
    r.axes = run.axes;
    r.metrics.set("chamfer_l1_avg", kChamfer[i]);
    if (!std::isnan(kHausdorff[i])) r.metrics.set("hausdorff", kHausdorff[i]);
    r.metrics.set("points_out", kPointsOut[i]);
    const double t = 0.001 * static_cast<double>(i + 1);
    r.metrics.set("time_s", t);
    r.metrics.set("time_s.filter", t);
    r.timings_s.set("filter", t);
    r.counts.set("points_in", 50);
    r.counts.set("points.filter", kPointsOut[i]);
    r.counts.set("points_out", kPointsOut[i]);
    return r;
}

std::vector<pcb::RunRecord> make_records(const pcb::Plan& plan) {
    std::vector<pcb::RunRecord> out;
    for (const auto& run : plan.runs) out.push_back(make_record(plan, run));
    return out;
}

// RFC 4180 reader: rows of fields; quoted fields may hold commas, quotes ("") and newlines.
std::vector<std::vector<std::string>> parse_csv(const std::string& text) {
    std::vector<std::vector<std::string>> rows;
    std::vector<std::string> row;
    std::string field;
    bool quoted = false;
    for (size_t i = 0; i < text.size(); ++i) {
        const char c = text[i];
        if (quoted && c == '"') {
            quoted = i + 1 < text.size() && text[i + 1] == '"';  // "" is a quote, " ends
            if (quoted) field += '"', ++i;
        } else if (quoted) {
            field += c;
        } else if (c == '"') {
            quoted = true;
        } else if (c == ',') {
            row.push_back(field), field.clear();
        } else if (c == '\n') {
            row.push_back(field), field.clear();
            rows.push_back(row), row.clear();
        } else {
            field += c;
        }
    }
    EXPECT_FALSE(quoted) << "unterminated quoted field";
    if (!field.empty() || !row.empty()) row.push_back(field), rows.push_back(row);
    return rows;
}

using pcb::test::TempDir;

std::vector<std::string> row_keys(const pcb::Table& t) {
    std::vector<std::string> out;
    for (const auto& r : t.rows) out.push_back(r.key);
    return out;
}

class ReportTables : public ::testing::Test {
protected:
    pcb::Plan plan = report_plan();
    std::vector<pcb::RunRecord> records = make_records(plan);
    std::vector<pcb::Table> tables = pcb::build_tables(plan, records);
    std::string id(size_t i) const { return plan.runs[i].run_id; }
};

TEST(ReportAggregate, HandValues) {
    const std::vector<double> v = {4.0, 1.0, 3.0, 2.0};
    EXPECT_DOUBLE_EQ(pcb::aggregate("mean", v), 2.5);
    EXPECT_DOUBLE_EQ(pcb::aggregate("median", v), 2.5);
    EXPECT_DOUBLE_EQ(pcb::aggregate("median", {3.0, 1.0, 2.0}), 2.0);
    EXPECT_DOUBLE_EQ(pcb::aggregate("median", {5.0}), 5.0);
    EXPECT_DOUBLE_EQ(pcb::aggregate("min", v), 1.0);
    EXPECT_DOUBLE_EQ(pcb::aggregate("max", v), 4.0);
    EXPECT_DOUBLE_EQ(pcb::aggregate("std", {2, 4, 4, 4, 5, 5, 7, 9}), std::sqrt(32.0 / 7.0));
    EXPECT_DOUBLE_EQ(pcb::aggregate("std", {1.0, 3.0}), std::sqrt(2.0));
    EXPECT_TRUE(std::isnan(pcb::aggregate("std", {1.0})));
    EXPECT_DOUBLE_EQ(pcb::aggregate("count", v), 4.0);
    EXPECT_DOUBLE_EQ(pcb::aggregate("count", {}), 0.0);
    for (const char* how : {"mean", "median", "min", "max", "std"})
        EXPECT_TRUE(std::isnan(pcb::aggregate(how, {}))) << how;
    EXPECT_THROW(pcb::aggregate("mode", v), pcb::Error);
}

TEST_F(ReportTables, KeysInPlanOrderAndCellsAggregated) {
    ASSERT_EQ(tables.size(), 6u);  // the split table gives two
    const pcb::Table& t = tables[0];
    EXPECT_EQ(t.title, "Chamfer, by noise and \"method\"");
    EXPECT_EQ(t.spec->rows, (std::vector<std::string>{"dataset.noise_sigma"}));
    EXPECT_EQ(row_keys(t), (std::vector<std::string>{"0.0", "0.01"}));
    EXPECT_EQ(t.col_names, (std::vector<std::string>{"identity", "random_sample"}));
    EXPECT_EQ(t.cells[0][1].values, (std::vector<double>{0.1234, 0.2345}));
    EXPECT_EQ(t.cells[0][1].run_ids, (std::vector<std::string>{id(1), id(2)}));
    EXPECT_EQ(t.cells[1][1].run_ids, (std::vector<std::string>{id(5)}));  // run 4 failed
    EXPECT_EQ(t.file_stem, "chamfer_by_noise_and_method");

    const pcb::Table& by_filter = tables[1];  // no cols: one column named by the value
    EXPECT_EQ(row_keys(by_filter),
              (std::vector<std::string>{"raw_in 100% & more", "random 0.5", "random 0.25"}));
    EXPECT_EQ(by_filter.col_names, (std::vector<std::string>{""}));
    EXPECT_EQ(pcb::address_of(by_filter, 0, 0, 0).col, "chamfer_l1_avg");
    EXPECT_EQ(by_filter.cells[0][0].run_ids, (std::vector<std::string>{id(0), id(3)}));

    const pcb::Table& hd = tables[2];  // missing metric (run 1) and failed run (4): no values
    EXPECT_TRUE(hd.cells[1][0].values.empty());
    EXPECT_TRUE(hd.cells[1][1].values.empty());
    EXPECT_EQ(hd.cells[1][1].run_ids.size(), 0u);
}

TEST_F(ReportTables, SplitMakesOneTablePerValue) {
    const pcb::Table& a = tables[3];
    const pcb::Table& b = tables[4];
    EXPECT_EQ(a.title, "Points kept at σ=0.0");
    EXPECT_EQ(b.title, "Points kept at σ=0.01");
    EXPECT_EQ(a.split_value, "0.0");
    EXPECT_EQ(b.split_value, "0.01");
    EXPECT_EQ(a.file_stem, "points_kept_at_0_0");
    EXPECT_EQ(b.file_stem, "points_kept_at_0_01");
    EXPECT_EQ(a.rows.size(), 3u);
    EXPECT_EQ(a.cells[1][0].run_ids, (std::vector<std::string>{id(1)}));
    EXPECT_EQ(b.cells[1][0].run_ids.size(), 0u);
    EXPECT_NE(pcb::render_markdown(a).find("| random 0.25 | 12 |"), std::string::npos);
    EXPECT_NE(pcb::render_markdown(b).find("| random 0.5 | — |"), std::string::npos);
    EXPECT_NE(pcb::render_markdown(b).find("| random 0.25 | 13 |"), std::string::npos);
}

TEST_F(ReportTables, TwoRowAxesTwoHeaderColumns) {
    const pcb::Table& t = tables[5];
    EXPECT_EQ(row_keys(t), (std::vector<std::string>{"0.0 / identity", "0.0 / random_sample",
                                                     "0.01 / identity", "0.01 / random_sample"}));
    EXPECT_EQ(t.rows[1].keys, (std::vector<std::string>{"0.0", "random_sample"}));
    EXPECT_EQ(pcb::render_markdown(t),
              "### Runs\n\n| dataset.noise_sigma | filter.method | points_out |\n|---|---|---:|\n"
              "| 0.0 | identity | 1 |\n| 0.0 | random_sample | 2 |\n| 0.01 | identity | 1 |\n"
              "| 0.01 | random_sample | 1 |\n\n_points_out, count over runs; — = no successful "
              "run_\n");
}

TEST_F(ReportTables, MarkdownExact) {
    EXPECT_EQ(pcb::render_markdown(tables[0]),
              "### Chamfer, by noise and \"method\"\n\n"
              "| dataset.noise_sigma | identity | random_sample |\n"
              "|---|---:|---:|\n"
              "| 0.0 | 2 | 0.179 |\n"
              "| 0.01 | 1.23e+04 | 0.333 |\n\n"
              "_chamfer_l1_avg, mean over runs; — = no successful run_\n");
    // median over (2, 12345.678) = 6173.839 with 4 digits; median of an even count.
    const std::string md = pcb::render_markdown(tables[1]);
    EXPECT_NE(md.find("| raw_in 100% & more | 6174 |\n"), std::string::npos) << md;
    EXPECT_NE(md.find("| random 0.25 | 0.2839 |\n"), std::string::npos) << md;
    EXPECT_NE(pcb::render_markdown(tables[2]).find("| random 0.5 | — | — |\n"), std::string::npos);
    // count over an empty cell is an empty cell too.
    pcb::TableSpec count_spec = *tables[2].spec;
    count_spec.values[0].cell = "{n}";
    count_spec.values[0].stats = {"n"};
    pcb::Table counted = tables[2];
    counted.spec = &count_spec;
    const std::string cmd = pcb::render_markdown(counted);
    EXPECT_NE(cmd.find("| raw_in 100% & more | 1 | 1 |\n| random 0.5 | — | — |\n"),
              std::string::npos)
        << cmd;
}

TEST_F(ReportTables, CsvOneLinePerCell) {
    const auto rows = parse_csv(pcb::render_csv(tables[0]));
    ASSERT_EQ(rows.size(), 5u);
    EXPECT_EQ(rows[0],
              (std::vector<std::string>{"table", "split", "block", "row:dataset.noise_sigma",
                                        "col:filter.method", "value", "value_name", "statistic",
                                        "number", "n", "reference", "difference", "run_ids"}));
    struct Expect {
        std::string row, col;
        double value;
        std::vector<size_t> runs;
    };
    const Expect expect[] = {{"0.0", "identity", 2.0, {0}},
                             {"0.0", "random_sample", (0.1234 + 0.2345) / 2.0, {1, 2}},
                             {"0.01", "identity", 12345.678, {3}},
                             {"0.01", "random_sample", 1.0 / 3.0, {5}}};
    for (size_t i = 0; i < 4; ++i) {
        const auto& f = rows[i + 1];
        ASSERT_EQ(f.size(), 13u);
        EXPECT_EQ(f[0], "Chamfer, by noise and \"method\"");
        EXPECT_EQ(f[1], "");
        EXPECT_EQ(f[2], "");
        EXPECT_EQ(f[3], expect[i].row);
        EXPECT_EQ(f[4], expect[i].col);
        EXPECT_EQ(f[5], "chamfer_l1_avg");
        EXPECT_EQ(f[6], "chamfer_l1_avg");
        EXPECT_EQ(f[7], "mean");
        EXPECT_EQ(std::stod(f[8]), expect[i].value) << f[8];
        EXPECT_EQ(f[9], std::to_string(expect[i].runs.size()));
        EXPECT_EQ(f[10], "");
        std::string ids;
        for (size_t r : expect[i].runs) ids += (ids.empty() ? "" : ";") + id(r);
        EXPECT_EQ(f[12], ids);
    }
    const auto hd = parse_csv(pcb::render_csv(tables[2]));
    ASSERT_EQ(hd.size(), 7u);
    EXPECT_EQ(hd[3],
              (std::vector<std::string>{"Hausdorff", "", "", "random 0.5", "0.0", "hausdorff",
                                        "hausdorff", "mean", "", "0", "", "", ""}));
    const auto split = parse_csv(pcb::render_csv(tables[4]));
    EXPECT_EQ(split[1][1], "0.01");
}

TEST_F(ReportTables, LatexBooktabsAndEscapes) {
    const std::string tex = pcb::render_latex(tables[1]);
    for (const char* s : {"\\toprule", "\\midrule", "\\bottomrule", "\\begin{tabular}{lr}"})
        EXPECT_NE(tex.find(s), std::string::npos) << s << "\n" << tex;
    EXPECT_NE(tex.find("filter & chamfer\\_l1\\_avg \\\\\n"), std::string::npos) << tex;
    EXPECT_NE(tex.find("raw\\_in 100\\% \\& more & 6174 \\\\\n"), std::string::npos) << tex;
    const std::string hd = pcb::render_latex(tables[2]);
    EXPECT_NE(hd.find("\\begin{tabular}{lrr}"), std::string::npos) << hd;
    EXPECT_NE(hd.find("random 0.5 & --- & --- \\\\\n"), std::string::npos) << hd;
    EXPECT_EQ(hd.find("—"), std::string::npos) << hd;
}

TEST_F(ReportTables, WiringWriteTablesFilesAndFormats) {
    TempDir dir;
    const std::string all = pcb::write_tables(dir.path, tables, {"md", "csv", "tex"});
    for (const auto& t : tables) {
        const fs::path base = fs::path(dir.path) / "tables" / t.file_stem;
        EXPECT_EQ(pcb::read_file(base.string() + ".md"), pcb::render_markdown(t));
        EXPECT_EQ(pcb::read_file(base.string() + ".csv"), pcb::render_csv(t));
        EXPECT_EQ(pcb::read_file(base.string() + ".tex"), pcb::render_latex(t));
        EXPECT_NE(all.find(pcb::render_markdown(t)), std::string::npos);
    }
    EXPECT_TRUE(fs::exists(dir.file("tables/points_kept_at_0_01.csv")));
    // A second report with fewer tables removes the tables it no longer has (a renamed title
    // left the old files behind, and scripts/reproduce copied them); other files stay.
    pcb::test::write_text(dir.file("tables/notes.txt"), "mine");
    pcb::write_tables(dir.path, {tables[0]}, {"md", "csv", "tex"});
    for (size_t i = 1; i < tables.size(); ++i)
        for (const char* ext : {".md", ".csv", ".tex"})
            EXPECT_FALSE(fs::exists(dir.file("tables/" + tables[i].file_stem + ext)))
                << tables[i].file_stem << ext;
    EXPECT_TRUE(fs::exists(dir.file("tables/" + tables[0].file_stem + ".md")));
    EXPECT_TRUE(fs::exists(dir.file("tables/notes.txt")));
    TempDir other;
    EXPECT_THROW(pcb::write_tables(other.path, tables, {"xls"}), pcb::Error);
    EXPECT_FALSE(fs::exists(other.file("tables/chamfer_by_filter.md")));
}

TEST(ReportPlots, WritePlotDataRemovesPlotsNoLongerDeclared) {
    TempDir dir;
    pcb::PlotSpec a, b;
    a.title = "A", a.file = "first", b.title = "B", b.file = "second";
    std::vector<pcb::PlotData> plots(2);
    plots[0].spec = &a, plots[1].spec = &b;
    plots[0].points.push_back({"", "s", "1", 0.5, 0.0, 1});
    EXPECT_EQ(pcb::write_plot_data(dir.path, plots), 2u);
    ASSERT_TRUE(fs::exists(dir.file("plots/second.csv")));
    pcb::test::write_text(dir.file("plots/notes.txt"), "mine");
    plots.pop_back();
    EXPECT_EQ(pcb::write_plot_data(dir.path, plots), 1u);
    EXPECT_TRUE(fs::exists(dir.file("plots/first.csv")));
    EXPECT_FALSE(fs::exists(dir.file("plots/second.csv")));
    EXPECT_TRUE(fs::exists(dir.file("plots/notes.txt")));
    const ojson index = ojson::parse(pcb::read_file(dir.file("plots/index.json")));
    ASSERT_EQ(index["plots"].size(), 1u);
    EXPECT_EQ(index["plots"][0]["file"], "first");
}

TEST(ReportRunsCsv, OneRowPerPlannedRunRoundTrips) {
    const pcb::Plan plan = report_plan();
    const std::vector<pcb::RunRecord> made = make_records(plan);
    std::map<std::string, pcb::RunRecord> stored;
    for (size_t i = 0; i < made.size(); ++i)
        if (i != 2) stored[made[i].run_id] = made[i];
    const std::vector<pcb::RunRecord> records = pcb::plan_records(plan, stored);
    ASSERT_EQ(records.size(), plan.runs.size());
    EXPECT_EQ(records[2].status, "missing");
    EXPECT_EQ(records[2].axes, plan.runs[2].axes);

    TempDir dir;
    const std::string path = dir.file("runs.csv");
    pcb::write_runs_csv(path, plan, records);
    const auto rows = parse_csv(pcb::read_file(path));
    ASSERT_EQ(rows.size(), 1 + plan.runs.size());
    std::vector<std::string> header = {"run_id", "status", "index"};
    for (const auto& a : plan.axis_names) header.push_back(a);
    for (const char* k : {"chamfer_l1_avg", "hausdorff", "points_out", "time_s", "time_s.filter",
                          "timings_s.filter", "counts.points_in", "counts.points.filter",
                          "counts.points_out", "error"})
        header.push_back(k);
    EXPECT_EQ(rows[0], header);
    EXPECT_NE(std::find(header.begin(), header.end(), "filter.ratio"), header.end());

    auto expect_cell = [](const std::string& field, const ojson& v, const std::string& where) {
        if (v.is_null()) {
            EXPECT_EQ(field, "") << where;
        } else if (v.is_string()) {
            EXPECT_EQ(field, v.get<std::string>()) << where;
        } else if (v.is_boolean()) {
            EXPECT_EQ(field, v.get<bool>() ? "true" : "false") << where;
        } else {
            ASSERT_TRUE(v.is_number()) << where;
            EXPECT_EQ(std::stod(field), v.get<double>()) << where << " " << field;
        }
    };
    for (size_t i = 0; i < records.size(); ++i) {
        const auto& f = rows[i + 1];
        const ojson r = pcb::to_json(records[i]);  // its stored form, counts as integers
        ASSERT_EQ(f.size(), header.size()) << i;
        EXPECT_EQ(f[0], plan.runs[i].run_id);
        EXPECT_EQ(f[1], i == 2 ? "missing" : i == kFailed ? "failed" : "ok");
        EXPECT_EQ(f[2], std::to_string(i));
        for (size_t c = 3; c + 1 < header.size(); ++c) {
            const std::string& h = header[c];
            const std::string where = "run " + std::to_string(i) + " " + h;
            const ojson* v = nullptr;
            if (c < 3 + plan.axis_names.size()) {
                if (r["axes"].contains(h)) v = &r["axes"][h];
            } else if (h.rfind("timings_s.", 0) == 0) {
                if (r["timings_s"].contains(h.substr(10))) v = &r["timings_s"][h.substr(10)];
            } else if (h.rfind("counts.", 0) == 0) {
                if (r["counts"].contains(h.substr(7))) v = &r["counts"][h.substr(7)];
            } else if (r["metrics"].contains(h)) {
                v = &r["metrics"][h];
            }
            if (v) {
                expect_cell(f[c], *v, where);
            } else {
                EXPECT_EQ(f[c], "") << where;
            }
        }
        EXPECT_EQ(f.back(), i == kFailed ? "stage 'filter': bad \"ratio\", really" : "");
    }
    // Values print in shortest round-trip form; strings with commas are quoted.
    const std::string text = pcb::read_file(path);
    EXPECT_NE(text.find(",0.3333333333333333,"), std::string::npos);
    EXPECT_NE(text.find(",0.1234,"), std::string::npos);
    EXPECT_NE(text.find(",\"noise 0.0, bunny\","), std::string::npos);
    EXPECT_NE(text.find(",\"stage 'filter': bad \"\"ratio\"\", really\"\n"), std::string::npos);
}

// Manifest validation accepts a split on an axis only some runs have (filter.ratio: the identity
// runs have none). Rows and cols key a missing axis as ""; the split must do the same, not read
// past the end of the run's axes. Run in a child process: that read aborts a build with asserts.
TEST(ReportSplitDeathTest, AxisMissingFromSomeRunsGivesAnEmptySplitValue) {
    GTEST_FLAG_SET(death_test_style, "threadsafe");
    const pcb::Plan plan = pcb::make_plan(ojson::parse(R"({
      "name": "split_partial",
      "dataset": {"generator": "mesh_sample", "params": {"points": 5, "gt_points": 5}},
      "stages": {"filter": [{"method": "identity", "label": "raw"},
                            {"method": "random_sample", "grid": {"ratio": [0.5, 0.25]},
                             "label": "r {ratio}"}]},
      "metrics": ["points_out"],
      "tables": [{"title": "Kept", "rows": "filter", "value": "points_out",
                  "split": "filter.ratio"}]})"),
                                          "m.json");
    ASSERT_FALSE(plan.runs[0].axes.contains("filter.ratio"));
    std::vector<pcb::RunRecord> records;
    for (const auto& run : plan.runs) {
        pcb::RunRecord r;
        r.run_id = run.run_id;
        r.index = run.index;
        r.axes = run.axes;
        r.metrics.set("points_out", 5.0);
        records.push_back(r);
    }
    EXPECT_EXIT(
        {
            const auto t = pcb::build_tables(plan, records);
            const bool ok = t.size() == 3 && t[0].split_value == "" && t[1].split_value == "0.5" &&
                            t[2].split_value == "0.25" && t[0].rows.size() == 1 &&
                            t[0].rows[0].key == "raw";
            std::exit(ok ? 0 : 1);
        },
        ::testing::ExitedWithCode(0), "");
}

}  // namespace
