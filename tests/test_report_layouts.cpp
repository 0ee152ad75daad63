// Paper-layout tables, references and claims (harness/tables, harness/report_claims) over
// records fabricated by hand, so that every cell, difference and verdict is known: several
// values side by side, statistics in one cell, record filters, tags as axes, row blocks,
// multi-level headers (Markdown, LaTeX, HTML), counts and timings as values; and the bad specs
// that stop a manifest before any run, each with its JSON pointer.
#include <gtest/gtest.h>

#include <cmath>

#include "core/error.hpp"
#include "core/fs.hpp"
#include "harness/manifest.hpp"
#include "harness/report_claims.hpp"
#include "harness/tables.hpp"
#include "test_util.hpp"

namespace {

using pcb::ojson;

// Plan order: noise slowest (0.0, 0.01), then raw, random 0.5, random 0.25. Run 4 failed.
const char* kManifest = R"JSON({
  "name": "layouts", "seed": 5,
  "dataset": {"generator": "mesh_sample", "params": {"mesh": "bunny00", "points": 50, "gt_points": 50},
              "grid": {"noise_sigma": [0.0, 0.01]}},
  "stages": {"filter": [
    {"method": "identity", "label": "raw", "tags": {"family": "none"}},
    {"method": "random_sample", "grid": {"ratio": [0.5, 0.25]}, "label": "random {ratio}",
     "tags": {"family": "random", "r": "{ratio}"}}]},
  "metrics": ["chamfer_l1_avg", "hausdorff", "points_out", "time_s"],
  "tables": [
    {"id": "groups", "title": "Groups", "rows": "filter.method",
     "values": [
       {"value": "chamfer_l1_avg", "label": "CD", "cell": "{mean} ± {std}", "decimals": 2},
       {"value": "hausdorff", "label": "HD", "where": {"hausdorff": {"<": 1.0}},
        "cell": "{median} ({n})", "digits": 3},
       {"value": "counts.points.filter", "label": "pts", "cell": "{max}"},
       {"value": "timings_s.filter", "label": "t (ms)", "scale": 1000, "cell": "{sum}"}]},
    {"id": "blocks", "title": "Blocks", "rows": "filter", "blocks": "family",
     "block_title": "family {family}", "cols": "dataset.noise_sigma",
     "values": [{"value": "chamfer_l1_avg", "label": "CD"}, {"value": "hausdorff", "label": "HD"}],
     "reference": {"source": "paper T1", "cells": [
       {"block": "random", "row": "random 0.25", "col": "0.01", "value": "CD", "ref": 5.5},
       {"row": "raw", "cols": {"0.0": 0.25}, "value": "HD"}]}},
    {"id": "random_only", "file": "only_random", "title": "Random only", "rows": "r", "value": "chamfer_l1_avg",
     "where": {"family": "random", "r": {"in": ["0.25", 0.5]}}, "cell": "{mean}"}
  ],
  "claims": [
    {"id": "below", "claim": "random below raw", "table": "blocks", "check": "below",
     "a": {"row": "random 0.25", "value": "CD"}, "b": {"row": "raw", "block": "none"}},
    {"id": "above", "claim": "random above raw", "table": "blocks", "check": "above",
     "a": {"row": "random 0.25", "value": "CD"}, "b": {"row": "raw", "block": "none"},
     "source": "Sec. 4"},
    {"id": "lowest", "claim": "identity lowest", "table": "groups", "check": "lowest",
     "a": {"row": "identity"}, "at_least": 3},
    {"id": "within", "claim": "within 0.3 of the paper", "table": "blocks", "check": "within",
     "a": {}, "tolerance": 0.3},
    {"id": "within_rel", "claim": "within 10 % of the paper", "table": "blocks",
     "check": "within", "a": {}, "tolerance": 0.1, "relative": true},
    {"id": "nodata", "claim": "a failed cell", "table": "blocks", "check": "below",
     "a": {"row": "random 0.5", "col": "0.01"}, "than": 10},
    {"id": "than", "claim": "CD below 3 somewhere", "table": "groups", "check": "below",
     "a": {"value": "CD"}, "than": 3, "at_least": 1},
    {"id": "self", "claim": "CD below identity's", "table": "groups", "check": "below",
     "a": {"value": "CD"}, "b": {"row": "identity"}},
    {"id": "other_value", "claim": "identity HD below its CD", "table": "groups", "check": "below",
     "a": {"row": "identity", "value": "HD"}, "b": {"value": "CD"}},
    {"id": "partner_failed", "claim": "random 0.5 below random 0.25", "table": "blocks",
     "check": "below", "a": {"row": "random 0.25", "value": "CD"}, "b": {"row": "random 0.5"}},
    {"id": "factor", "claim": "random 3 times raw", "table": "blocks", "check": "above",
     "a": {"row": "random 0.25", "value": "CD"}, "b": {"row": "raw", "block": "none"},
     "factor": 3}
  ]
})JSON";

const double kChamfer[] = {1, 2, 4, 3, 100, 6};
const double kHausdorff[] = {0.5, 2.0, 0.25, 1.5, 9, 0.75};
const double kPoints[] = {50, 25, 12, 50, 25, 13};

pcb::Plan plan_of(const ojson& m) { return pcb::make_plan(m, "m.json"); }

std::vector<pcb::RunRecord> records_of(const pcb::Plan& plan) {
    std::vector<pcb::RunRecord> out;
    for (const auto& run : plan.runs) {
        const size_t i = run.index;
        pcb::RunRecord r;
        r.run_id = run.run_id;
        r.index = i;
        r.axes = run.axes;
        if (i == 4) r.fail("failed", "boom");
        r.metrics.set("chamfer_l1_avg", kChamfer[i]);
        r.metrics.set("hausdorff", kHausdorff[i]);
        r.counts.set("points.filter", kPoints[i]);
        r.timings_s.set("filter", 0.001 * static_cast<double>(i + 1));
        out.push_back(r);
    }
    return out;
}

class Layouts : public ::testing::Test {
protected:
    pcb::Plan plan = plan_of(ojson::parse(kManifest));
    std::vector<pcb::RunRecord> records = records_of(plan);
    std::vector<pcb::Table> tables = pcb::build_tables(plan, records);
};

TEST_F(Layouts, ValuesSideBySideWithStatisticsFiltersCountsAndTimings) {
    ASSERT_EQ(tables.size(), 3u);
    // CD: identity runs 0, 3 -> 1, 3: mean 2, sample std sqrt(2); random_sample runs 1, 2, 5
    // (4 failed) -> 2, 4, 6: mean 4, std 2. HD below 1: identity run 0 (0.5); random runs 2, 5
    // (0.25, 0.75): median 0.5 of 2. Points: max 50 and 25. Time: 1 + 4 ms; 2 + 3 + 6 ms.
    EXPECT_EQ(pcb::render_markdown(tables[0]),
              "### Groups\n\n"
              "| filter.method | CD | HD | pts | t (ms) |\n"
              "|---|---:|---:|---:|---:|\n"
              "| identity | 2.00 ± 1.41 | 0.5 (1) | 50 | 5 |\n"
              "| random_sample | 4.00 ± 2.00 | 0.5 (2) | 25 | 11 |\n\n"
              "_CD: chamfer_l1_avg {mean} ± {std}; HD: hausdorff {median} ({n}) where hausdorff "
              "< 1.0; pts: counts.points.filter {max}; t (ms): timings_s.filter × 1000 {sum} over "
              "the ok runs; — = no run_\n");
    EXPECT_DOUBLE_EQ(pcb::cell_stat(tables[0].cells[0][0], "std", plan.tables[0].values[0]),
                     std::sqrt(2.0));
}

TEST_F(Layouts, TagsBlocksMultiLevelHeadersAndReferences) {
    const pcb::Table& t = tables[1];
    EXPECT_EQ(t.block_keys, (std::vector<std::string>{"none", "random"}));
    EXPECT_EQ(pcb::render_markdown(t),
              "### Blocks\n\n"
              "| filter | 0.0 |  | 0.01 |  |\n"
              "|---|---:|---:|---:|---:|\n"
              "| | **CD** | **HD** | **CD** | **HD** |\n"
              "| **family none** | | | | |\n"
              "| raw | 1 | 0.5 (0.25, +0.25) | 3 | 1.5 |\n"
              "| **family random** | | | | |\n"
              "| random 0.5 | 2 | 2 | — | — |\n"
              "| random 0.25 | 4 | 0.25 | 6 (5.5, +0.5) | 0.75 |\n\n"
              "_CD: chamfer_l1_avg {mean}; HD: hausdorff {mean} over the ok runs; — = no run; "
              "(x, ±d): paper T1 x, ours − it d_\n");
    EXPECT_EQ(pcb::render_latex(t),
              "% Generated by pcbench report; needs \\usepackage{booktabs}\n"
              "\\begin{table}[t]\n\\centering\n\\caption{Blocks}\n"
              "\\begin{tabular}{lrrrr}\n\\toprule\n"
              " & \\multicolumn{2}{c}{0.0} & \\multicolumn{2}{c}{0.01} \\\\\n"
              "\\cmidrule(lr){2-3}\\cmidrule(lr){4-5}\n"
              "filter & CD & HD & CD & HD \\\\\n"
              "\\midrule\n"
              "\\multicolumn{5}{l}{\\emph{family none}} \\\\\n"
              "raw & 1 & 0.5 (0.25, +0.25) & 3 & 1.5 \\\\\n"
              "\\midrule\n"
              "\\multicolumn{5}{l}{\\emph{family random}} \\\\\n"
              "random 0.5 & 2 & 2 & --- & --- \\\\\n"
              "random 0.25 & 4 & 0.25 & 6 (5.5, +0.5) & 0.75 \\\\\n"
              "\\bottomrule\n\\end{tabular}\n\\end{table}\n");
    const std::string html = pcb::render_html(t);
    for (const char* want :
         {"<th scope=\"col\" rowspan=\"2\">filter</th>", "<th scope=\"col\" colspan=\"2\">0.0</th>",
          "<th scope=\"col\" colspan=\"1\">HD</th>",
          "<tr class=\"block\"><th colspan=\"5\">family random</th></tr>",
          "data-block=\"random\" data-row=\"random 0.25\" data-col=\"0.01\" data-value=\"CD\" "
          "data-n=\"1\" data-number=\"6.0\"",
          ">6 (5.5, +0.5)</td>", ">—</td>"})
        EXPECT_NE(html.find(want), std::string::npos) << want << "\n" << html;
    // CSV: one line per cell; the reference and difference beside the number.
    const std::string csv = pcb::render_csv(t);
    EXPECT_NE(csv.find("table,split,block,row:filter,col:dataset.noise_sigma,value,value_name,"
                       "statistic,number,n,reference,difference,run_ids\n"),
              std::string::npos)
        << csv;
    EXPECT_NE(csv.find("Blocks,,random,random 0.25,0.01,CD,chamfer_l1_avg,mean,6.0,1,5.5,0.5," +
                       plan.runs[5].run_id + "\n"),
              std::string::npos)
        << csv;
}

TEST_F(Layouts, AxisFiltersShapeTheLayout) {
    const pcb::Table& t = tables[2];  // family = random, r in {0.25, 0.5}: raw is not a row
    ASSERT_EQ(t.rows.size(), 2u);
    EXPECT_EQ(t.file_stem, "only_random");  // its "file"; the others the slug of their title
    EXPECT_EQ(tables[1].file_stem, "blocks");
    EXPECT_EQ(t.rows[0].key, "0.5");
    EXPECT_EQ(t.rows[1].key, "0.25");
    EXPECT_EQ(pcb::cell_number(t.cells[0][0], plan.tables[2].values[0]), 2.0);  // run 4 failed
    EXPECT_EQ(pcb::cell_number(t.cells[1][0], plan.tables[2].values[0]), 5.0);  // (4 + 6) / 2
    // An order comparison on a tag filled from a number parameter.
    ojson m = ojson::parse(kManifest);
    m["tables"][2]["where"] = ojson::parse(R"({"r": {"<": 0.4}})");
    const pcb::Plan p = plan_of(m);
    const auto filtered = pcb::build_tables(p, records_of(p));
    ASSERT_EQ(filtered[2].rows.size(), 1u);
    EXPECT_EQ(filtered[2].rows[0].key, "0.25");
}

TEST_F(Layouts, TagsAreAxesButNotPartOfTheRunId) {
    ojson m = ojson::parse(kManifest);
    for (auto& e : m["stages"]["filter"]) e.erase("tags");
    m.erase("tables");
    m.erase("claims");
    const pcb::Plan bare = plan_of(m);
    ASSERT_EQ(bare.runs.size(), plan.runs.size());
    for (size_t i = 0; i < plan.runs.size(); ++i)
        EXPECT_EQ(bare.runs[i].run_id, plan.runs[i].run_id);
    EXPECT_EQ(plan.runs[1].axes["r"], 0.5);  // "{ratio}" alone: the parameter's own value
    EXPECT_EQ(plan.runs[0].axes["family"], "none");
    EXPECT_FALSE(plan.runs[0].axes.contains("r"));
}

TEST_F(Layouts, ClaimsVerdictsAndNumbers) {
    const auto res = pcb::evaluate_claims(plan, tables);
    ASSERT_EQ(res.size(), 11u);
    auto verdict = [&](size_t i) {
        return res[i].verdict + " " + std::to_string(res[i].passed) + "/" +
               std::to_string(res[i].evaluated) + " need " + std::to_string(res[i].needed) +
               " nodata " + std::to_string(res[i].without_data);
    };
    // random 0.25 CD: 4 vs raw 1 (0.0), 6 vs raw 3 (0.01): never below, always above.
    EXPECT_EQ(verdict(0), "does not hold 0/2 need 2 nodata 0");
    EXPECT_EQ(verdict(1), "holds 2/2 need 2 nodata 0");
    EXPECT_EQ(res[1].checks[1].other, 3.0);
    // identity vs random_sample per column: CD 2 < 4, HD 0.5 <= 0.5 (tie), pts 50 > 25, t 5 < 11.
    EXPECT_EQ(verdict(2), "holds 3/4 need 3 nodata 0");
    EXPECT_FALSE(res[2].checks[2].passed);
    // references: raw HD 0.5 vs 0.25 (0.25 <= 0.3), random 0.25 CD 6 vs 5.5 (0.5 > 0.3); the other
    // ten cells have no reference. Relative 10 %: 0.25 > 0.025, 0.5 <= 0.55.
    EXPECT_EQ(verdict(3), "does not hold 1/2 need 2 nodata 10");
    EXPECT_EQ(verdict(4), "does not hold 1/2 need 2 nodata 10");
    EXPECT_TRUE(res[4].checks[10].passed);                 // random 0.25, 0.01, CD
    EXPECT_EQ(verdict(5), "no data 0/0 need 0 nodata 2");  // the failed run's cells
    EXPECT_EQ(verdict(6), "holds 1/2 need 1 nodata 0");    // CD 2 < 3, 4 > 3
    // b names some of a's own cells: identity is not compared with itself; random 4 > 2.
    EXPECT_EQ(verdict(7), "does not hold 0/1 need 1 nodata 0");
    // No column axes: naming another value names its column too (HD 0.5 < CD 2 of identity).
    EXPECT_EQ(verdict(8), "holds 1/1 need 1 nodata 0");
    // random 0.25 vs random 0.5: 4 vs 2 at 0.0; at 0.01 the partner's run failed: no data.
    EXPECT_EQ(verdict(9), "does not hold 0/1 need 1 nodata 1");
    // factor 3: 4 > 3 x 1 at 0.0, but not 6 > 3 x 3 at 0.01.
    EXPECT_EQ(verdict(10), "does not hold 1/2 need 2 nodata 0");
    const std::string md = pcb::render_claims_markdown(res);
    EXPECT_NE(md.find("- **holds** — random above raw (Sec. 4): 2 of 2 cells (needs all); table "
                      "`blocks`\n  - random, random 0.25, 0.0, CD: 4 > 1 (raw) ✓\n"),
              std::string::npos)
        << md;
    EXPECT_NE(md.find("- **no data** — a failed cell: no cell has data (2 cell(s) named); table "
                      "`blocks`\n  - random, random 0.5, 0.01, CD: no data"),
              std::string::npos)
        << md;
    EXPECT_NE(md.find("  - identity, HD: 0.5 ≤ 0.5 (best other: random_sample) ✓\n"),
              std::string::npos)
        << md;
    EXPECT_NE(md.find("  - identity, CD: 2.00 < 3 ✓\n"), std::string::npos) << md;  // decimals 2
    EXPECT_NE(md.find("  - random, random 0.25, 0.0, CD: 4 > 3 × 1 (raw) ✓\n"), std::string::npos)
        << md;
    const std::string html = pcb::render_claims_html(res);
    EXPECT_NE(html.find("data-claim=\"nodata\" data-verdict=\"no data\""), std::string::npos);
    EXPECT_NE(html.find("data-claim=\"lowest\" data-verdict=\"holds\""), std::string::npos);
}

// A spec error stops the plan with its JSON pointer (docs/reports.md); `pcbench run` exits 2.
void expect_fails_at(const std::string& pointer_path, const ojson& value, const std::string& at,
                     const std::string& says) {
    ojson m = ojson::parse(kManifest);
    m[ojson::json_pointer(pointer_path)] = value;
    try {
        plan_of(m);
        ADD_FAILURE() << pointer_path << " = " << value.dump() << ": no error";
    } catch (const pcb::ManifestError& e) {
        const std::string what = e.what();
        EXPECT_NE(what.find("m.json: " + at + ": "), std::string::npos) << what;
        EXPECT_NE(what.find(says), std::string::npos) << what;
    }
}

TEST(LayoutSpecs, BadSpecsNameTheirPointer) {
    expect_fails_at("/claims/10/factor", 0, "/claims/10/factor", "expected a number > 0");
    expect_fails_at("/claims/2/factor", 2, "/claims/2/factor", "only \"below\" and \"above\"");
    expect_fails_at("/tables/0/values/0/value", "psnr", "/tables/0/values/0/value", "psnr");
    expect_fails_at("/tables/0/values/0/cell", "{mode}", "/tables/0/values/0/cell", "{mode}");
    expect_fails_at("/tables/0/values/0/cell", "{mean", "/tables/0/values/0/cell", "unclosed");
    expect_fails_at("/tables/0/values/0/cell", "mean", "/tables/0/values/0/cell", "no statistic");
    expect_fails_at("/tables/0/values/1/cell", "{pooled}", "/tables/0/values/1/cell", "pooled");
    expect_fails_at("/tables/0/values/2/value", "timings_s.upsample", "/tables/0/values/2/value",
                    "timings_s.upsample");
    expect_fails_at("/tables/1/blocks", "famly", "/tables/1/blocks", "famly");
    expect_fails_at("/tables/1/block_title", "x {radius}", "/tables/1/block_title", "radius");
    expect_fails_at("/tables/0/where", ojson::parse(R"({"nope": 1})"), "/tables/0/where/nope",
                    "neither an axis nor a value");
    expect_fails_at("/tables/0/where", ojson::parse(R"({"hausdorff": {"~": 1}})"),
                    "/tables/0/where/hausdorff/~0", "unknown comparison");
    expect_fails_at("/tables/0/where", ojson::parse(R"({"hausdorff": "low"})"),
                    "/tables/0/where/hausdorff", "number");
    expect_fails_at("/tables/1/reference/cells/0/row", "random 0.7", "/tables/1/reference/cells/0",
                    "no row 'random 0.7'");
    expect_fails_at("/tables/1/reference/cells/0/col", "0.02", "/tables/1/reference/cells/0",
                    "no col '0.02'");
    expect_fails_at("/tables/1/reference/cells/1/cols", ojson::parse(R"({"0.5": 1})"),
                    "/tables/1/reference/cells/1/cols/0.5", "no col '0.5'");
    expect_fails_at("/tables/1/reference/cells/0/ref", "5.5", "/tables/1/reference/cells/0/ref",
                    "number");
    expect_fails_at("/claims/0/table", "nope", "/claims/0/table", "no table with id 'nope'");
    expect_fails_at("/claims/0/check", "best", "/claims/0/check", "best");
    expect_fails_at("/claims/0/a/row", "random 0.3", "/claims/0/a", "no row 'random 0.3'");
    expect_fails_at("/claims/0/b", ojson::parse(R"({"value": "EMD"})"), "/claims/0/b",
                    "no value 'EMD'");
    expect_fails_at("/claims/0/than", 1.0, "/claims/0/b", "\"b\" (other cells) or \"than\"");
    expect_fails_at("/claims/2/tolerance", 1.0, "/claims/2/tolerance", "only \"within\"");
    expect_fails_at("/claims/3/tolerance", -1.0, "/claims/3/tolerance", ">= 0");
    expect_fails_at("/stages/filter/0/tags", ojson::parse(R"({"filter": "x"})"),
                    "/stages/filter/0/tags/filter", "name of an axis");
    expect_fails_at("/stages/filter/0/tags", ojson::parse(R"({"t": [1]})"),
                    "/stages/filter/0/tags/t", "expected a string");
    expect_fails_at("/stages/filter/1/tags/r", "{radius}", "/stages/filter/1/tags/r", "radius");
    expect_fails_at("/tables/2/file", "Only random", "/tables/2/file", "file stem");
    expect_fails_at("/tables/0/rows", ojson::array(), "/tables/0/rows", "at least one axis");
    expect_fails_at("/tables/1/block_title", "{dataset}", "/tables/1/block_title",
                    "not one of the table's \"blocks\"");
    expect_fails_at("/tables/0/where", ojson::parse(R"({"hausdorff": {"in": ["a"]}})"),
                    "/tables/0/where/hausdorff/in", "list of numbers");
    expect_fails_at("/tables/1/reference/cells/0/value", "", "/tables/1/reference/cells/0",
                    "names 2 cells");  // CD and HD of that row and column
    expect_fails_at("/claims/6/at_least", 3, "/claims/6/at_least", "asks for 3 cells of the 2");
    expect_fails_at("/claims/2/among", "col", "/claims/2/among", "no column axes");
    expect_fails_at("/claims/0/b", ojson::parse(R"({"row": "random 0.25"})"), "/claims/0/b",
                    "no cell to compare with");
    expect_fails_at("/plots", ojson::parse(R"([{"x": "filter", "y": "hausdorff"},
                                               {"x": "filter", "y": "hausdorff", "type": "bar"}])"),
                    "/plots/1/title", "a second plot with file 'hausdorff_vs_filter'");
    expect_fails_at("/stages/filter/0/tags", ojson::parse(R"({"filter.ratio": 1})"),
                    "/stages/filter/0/tags/filter.ratio", "axis of other runs");
    expect_fails_at("/dataset/tags", ojson::parse(R"({"family": "x"})"),
                    "/stages/filter/0/tags/family", "set by two entries of the same run");
    expect_fails_at("/tables/2/id", "groups", "/tables/2/id", "a second table with id 'groups'");
    {  // without an "id", a title whose slug is taken gets "_2"
        ojson m = ojson::parse(kManifest);
        m["tables"][2].erase("id");
        m["tables"][2]["title"] = "groups";
        EXPECT_EQ(plan_of(m).tables[2].id, "groups_2");
    }
    expect_fails_at("/plots",
                    ojson::parse(R"([{"x": "filter", "y": "hausdorff", "error": "sem"}])"),
                    "/plots/0/error", "\"std\"");
    expect_fails_at("/plots", ojson::parse(R"([{"x": "filter", "y": "hausdorff", "split": "s"}])"),
                    "/plots/0/split", "'s'");
}

}  // namespace

namespace {

// A key given twice (a second "tables" would silently replace the first) is an error naming the
// object's JSON pointer.
TEST(LayoutSpecs, DuplicateKeysAreAnError) {
    pcb::test::TempDir dir;
    const std::string path = dir.file("m.json");
    auto message = [&](const std::string& text) -> std::string {
        pcb::atomic_write_string(path, text);
        try {
            pcb::load_plan(path);
        } catch (const pcb::ManifestError& e) {
            return e.what();
        }
        return "(no error)";
    };
    const std::string base = kManifest;
    std::string twice = base;
    twice.insert(twice.rfind('}'), R"(, "tables": [])");
    EXPECT_EQ(message(twice),
              path + ": the top level: key \"tables\" appears twice; merge the two");
    std::string nested = base;
    const std::string raw = R"("label": "raw",)";
    nested.insert(nested.find(raw), R"("label": "r0", )");
    EXPECT_EQ(message(nested),
              path + ": /stages/filter/0: key \"label\" appears twice; merge the two");
    std::string in_list = base;
    const std::string claim = R"("id": "above",)";
    in_list.insert(in_list.find(claim), R"("check": "above", )");
    EXPECT_EQ(message(in_list), path + ": /claims/1: key \"check\" appears twice; merge the two");
    EXPECT_NO_THROW(pcb::load_plan((pcb::atomic_write_string(path, base), path)));
}

}  // namespace

namespace {

// A bad spec stops `pcbench run` before any run: exit status 2, the JSON pointer in the message,
// no results folder.
TEST(LayoutSpecs, RunExitsTwoBeforeAnyRun) {
    pcb::test::TempDir dir;
    ojson m = ojson::parse(kManifest);
    m["claims"][0]["a"]["row"] = "random 0.3";
    const std::string path = dir.file("bad.json");
    pcb::atomic_write_string(path, m.dump(2));
    const auto r = pcb::test::run_command({PCB_CLI, "run", path, "--out", dir.file("out"), "-q"});
    EXPECT_EQ(r.status, 2) << r.output;
    EXPECT_NE(r.output.find(path + ": /claims/0/a: no row 'random 0.3'"), std::string::npos)
        << r.output;
    EXPECT_FALSE(std::filesystem::exists(dir.file("out")));
}

}  // namespace
