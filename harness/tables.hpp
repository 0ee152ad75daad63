// Tables declared in a manifest, from the stored records: rows x cols of one metric value,
// aggregated over the runs of each cell (mean, median, min, max, std = sample std, count, or
// pooled: the value over all points of all runs, for metrics that support it), one
// table per value of the split axis. Written as Markdown, CSV (long form: one line per cell with
// the run ids behind it) and LaTeX (booktabs). An empty cell is "—" ("---" in LaTeX).
#pragma once

#include <map>
#include <string>
#include <vector>

#include "harness/manifest.hpp"
#include "harness/record.hpp"

namespace pcb {

/// Aggregate of `values` by name; NaN when undefined (no values, or std of fewer than two).
double aggregate(const std::string& how, std::vector<double> values);

struct TableCell {
    std::vector<double> values;
    std::vector<std::string> run_ids;
    std::vector<std::map<std::string, double>> pool_stats;  // for aggregate "pooled"
};

/// The cell's number: the aggregate of its values, or for "pooled" the metric's pool function over
/// the runs' sufficient statistics (all points of all runs). NaN when undefined.
double cell_value(const TableCell& cell, const TableSpec& spec);

struct Table {
    std::string title, file_stem, split_value;
    std::vector<std::string> row_names, col_names;  // rendered keys
    std::string row_header;
    std::vector<std::vector<TableCell>> cells;  // [row][col]
    const TableSpec* spec = nullptr;
};

/// Builds every table of the plan (one per split value) from records in plan order.
std::vector<Table> build_tables(const Plan& plan, const std::vector<RunRecord>& records);

std::string render_markdown(const Table& t);
std::string render_csv(const Table& t);
std::string render_latex(const Table& t);

/// Writes DIR/tables/<stem>.{md,csv,tex} for the requested formats; returns all Markdown.
std::string write_tables(const std::string& out_dir, const std::vector<Table>& tables,
                         const std::vector<std::string>& formats);

}  // namespace pcb
