// Tables declared in a manifest, from the stored records (docs/reports.md "Tables"). A table has
// rows (one or more axes), optional column axes and row blocks, one table per value of its split
// axis, and one or more values side by side (column groups: RTE, RRE, Fail % ...); each cell
// formats statistics of the values of its runs ("{mean} ± {std}", "{median}", "{n}", "{pooled}")
// over the runs with status ok that pass the table's and the value's filters ("where"). The
// layout (splits, blocks, rows, columns) comes from the plan, so a cell whose runs all failed is
// there, empty ("—"). A reference number (the paper's) is printed beside a cell with the
// difference. Written as Markdown, CSV (long form: one line per cell and statistic, with the run
// ids behind it), LaTeX (booktabs, multi-level headers) and HTML.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "harness/manifest.hpp"
#include "harness/record.hpp"

namespace pcb {

/// Aggregate of `values` by name; NaN when undefined (no values, or std of fewer than two).
/// Names: mean, median, min, max, std (sample, n-1), count / n, sum.
double aggregate(const std::string& how, std::vector<double> values);

/// A run's value of an axis as text, "" when the run lacks it (filter.leaf_m of an identity run).
std::string axis_text(const ojson& axes, const std::string& name);
/// The position of `key` in `list`, appended when absent (first-seen order).
size_t index_of(std::vector<std::string>& list, const std::string& key);
/// Whether `s` is a whole finite number (into `out`).
bool text_number(const std::string& s, double& out);
/// A number as a value's cells print it: its decimals, else integral as an integer, else digits.
std::string format_number_as(double v, const ValueSpec& spec);

/// A run's value by name: a metric value, "counts.<name>" or "timings_s.<name>".
std::optional<double> record_value(const RunRecord& r, const std::string& name);

/// Whether the run passes every filter (axis filters on its axes, value filters on its values; a
/// run without the value fails a value filter).
bool passes(const std::vector<RecordFilter>& filters, const RunRecord& r);

struct TableCell {
    std::vector<double> values;  // times the value's scale
    std::vector<std::string> run_ids;
    std::vector<std::map<std::string, double>> pool_stats;  // for {pooled}
    std::optional<double> reference;
};

/// A statistic of the cell ("mean", "std", "n", "pooled", ...); NaN when undefined.
double cell_stat(const TableCell& cell, const std::string& stat, const ValueSpec& value);
/// The cell's number: its first statistic (what references, differences and claims use).
double cell_number(const TableCell& cell, const ValueSpec& value);

struct TableRow {
    size_t block = 0;               // index into Table::block_keys
    std::vector<std::string> keys;  // one per row axis
    std::string key;                // keys joined by " / " (references and claims name it)
};

struct Table {
    std::string id, title, file_stem, split_value;
    const TableSpec* spec = nullptr;
    std::vector<std::string> block_keys, block_titles;  // one "" when the table has no blocks
    std::vector<TableRow> rows;                         // grouped by block, first-seen order
    std::vector<std::vector<std::string>> col_keys;     // per column group, one per column axis
    std::vector<std::string> col_names;                 // per column group, joined by " / "
    std::vector<std::vector<TableCell>> cells;          // [row][group * values + value]
    size_t value_count() const { return spec->values.size(); }
    const TableCell& cell(size_t row, size_t group, size_t value) const {
        return cells[row][group * value_count() + value];
    }
};

/// Every table of the plan (one per split value), its layout from the plan's runs and its cells
/// from `records` (plan order, one per run: collect.hpp plan_records).
std::vector<Table> build_tables(const Plan& plan, const std::vector<RunRecord>& records);

/// The rendered keys of a cell: what references and claim selectors name.
struct CellAddress {
    std::string split, block, row, col, value;
};
CellAddress address_of(const Table& t, size_t row, size_t group, size_t value);
/// Whether the cell at `a` is one the selector names (an empty key names any).
bool matches(const CellSelector& s, const CellAddress& a);

/// The text of a cell ("0.123 ± 0.045", with " (ref, +diff)" when it has a reference), `empty`
/// when it has no number.
std::string cell_text(const TableCell& cell, const ValueSpec& value, const std::string& empty);

std::string render_markdown(const Table& t);
std::string render_csv(const Table& t);
std::string render_latex(const Table& t);
std::string render_html(const Table& t);  // a <table> element

/// Writes DIR/tables/<stem>.{md,csv,tex} for the requested formats (html belongs to the HTML
/// report); returns all Markdown.
std::string write_tables(const std::string& out_dir, const std::vector<Table>& tables,
                         const std::vector<std::string>& formats);

/// HTML escaping of text and attribute values (&, <, >, ", ').
std::string html_escape(const std::string& s);

}  // namespace pcb
