// The HTML report of a results folder (`pcbench report DIR --format html`): DIR/report/index.html
// and one page per run, DIR/report/runs/<run>.html. Every page is self-contained: inline CSS and
// JavaScript only, plot images embedded as data: URLs, and a Content-Security-Policy that lets
// the browser load nothing else, so the report opens offline and from any copy of the folder.
//
// index.html: the experiment (name, description, runs by status), the claims with their
// verdicts, the tables, the plots (DIR/<file>.png as drawn by scripts/plot.py, or a note that it
// is not drawn yet), the runs that did not succeed, and a table of the runs (the axes that vary,
// every metric value) that sorts by a click on a header and filters by the text of a row
// (index.html#filter=TEXT opens it filtered). Past kMaxIndexRuns runs it holds only the first
// ones, so the index stays a few MB; every run keeps its own page.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "harness/plan.hpp"
#include "harness/plots.hpp"
#include "harness/record.hpp"
#include "harness/report_claims.hpp"
#include "harness/tables.hpp"

namespace pcb {

/// Rows of the runs table of index.html at most (the first ones in plan order).
inline constexpr size_t kMaxIndexRuns = 4000;

/// The file name of a run's page under DIR/report/runs/ ("<run_id>.html"; characters other
/// than letters, digits, '-', '_' and '.' replaced by '_').
std::string run_page_name(const std::string& run_id);

/// Writes DIR/report/index.html and DIR/report/runs/<run>.html for each record (records in plan
/// order, as collect.hpp plan_records gives them); removes the pages of runs no longer there.
/// Throws pcb::Error when a file cannot be written.
void write_html_report(const std::string& dir, const Plan& plan,
                       const std::vector<RunRecord>& records, const std::vector<Table>& tables,
                       const std::vector<ClaimResult>& claims, const std::vector<PlotData>& plots);

/// Writes REPORTS_DIR/index.html: a link to NAME/index.html for each subfolder NAME that has
/// one (sorted by name), with the first heading of NAME/README.md when there is one.
void write_reports_index(const std::string& reports_dir);

/// Standard base64 (RFC 4648, with padding).
std::string base64_encode(const std::string& bytes);

}  // namespace pcb
