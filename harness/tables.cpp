#include "harness/tables.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <numeric>
#include <sstream>

#include "core/error.hpp"
#include "core/fs.hpp"
#include "core/registry.hpp"
#include "harness/collect.hpp"
#include "harness/labels.hpp"
#include "harness/specs.hpp"

namespace pcb {

double aggregate(const std::string& how, std::vector<double> v) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    if (how == "count") return static_cast<double>(v.size());
    if (v.empty()) return nan;
    const double n = static_cast<double>(v.size());
    const double mean = std::accumulate(v.begin(), v.end(), 0.0) / n;
    if (how == "mean") return mean;
    if (how == "min") return *std::min_element(v.begin(), v.end());
    if (how == "max") return *std::max_element(v.begin(), v.end());
    if (how == "median") {
        std::sort(v.begin(), v.end());
        const size_t m = v.size() / 2;
        return v.size() % 2 ? v[m] : 0.5 * (v[m - 1] + v[m]);
    }
    if (how == "std") {
        if (v.size() < 2) return nan;
        double ss = 0.0;
        for (double x : v) ss += (x - mean) * (x - mean);
        return std::sqrt(ss / (n - 1.0));
    }
    throw Error("unknown aggregate '" + how + "'");
}

double cell_value(const TableCell& cell, const TableSpec& spec) {
    if (spec.aggregate != "pooled") return aggregate(spec.aggregate, cell.values);
    const MetricOutput* out = Registry::get().output_for(spec.value);
    if (!out || !out->pool || cell.pool_stats.empty()) return std::nan("");
    return out->pool(cell.pool_stats);
}

namespace {

// A run's value of an axis, "" when the run lacks it (e.g. filter.leaf_m of an identity run).
std::string axis_text(const ojson& axes, const std::string& name) {
    auto it = axes.find(name);
    return it == axes.end() ? std::string() : format_value(*it);
}

std::string key_of(const ojson& axes, const std::vector<std::string>& names) {
    std::string k;
    for (const auto& n : names) k += (k.empty() ? "" : " / ") + axis_text(axes, n);
    return k.empty() ? "all" : k;
}

size_t index_of(std::vector<std::string>& list, const std::string& key) {
    auto it = std::find(list.begin(), list.end(), key);
    if (it != list.end()) return static_cast<size_t>(it - list.begin());
    list.push_back(key);
    return list.size() - 1;
}

std::string format_cell(const TableCell& c, const TableSpec& spec, const std::string& empty) {
    const double v = cell_value(c, spec);
    if (!std::isfinite(v) || (spec.aggregate == "count" && c.values.empty())) return empty;
    char buf[64];
    if (std::floor(v) == v && std::fabs(v) < 1e15)
        std::snprintf(buf, sizeof buf, "%.0f", v);
    else
        std::snprintf(buf, sizeof buf, "%.*g", spec.digits, v);
    return buf;
}

std::string latex_escape(const std::string& s) {
    std::string out;
    for (char c : s) {
        switch (c) {
            case '&':
            case '%':
            case '$':
            case '#':
            case '_':
            case '{':
            case '}':
                out += std::string("\\") + c;
                break;
            case '~':
                out += "\\textasciitilde{}";
                break;
            case '^':
                out += "\\textasciicircum{}";
                break;
            case '\\':
                out += "\\textbackslash{}";
                break;
            default:
                out += c;
        }
    }
    return out;
}

}  // namespace

std::vector<Table> build_tables(const Plan& plan, const std::vector<RunRecord>& records) {
    std::vector<Table> out;
    for (const auto& spec : plan.tables) {
        std::vector<std::string> splits;
        for (const auto& r : records)
            index_of(splits, spec.split ? axis_text(r.axes, *spec.split) : "");
        for (const auto& split : splits) {
            Table t;
            t.spec = &spec;
            t.split_value = split;
            ojson title_values = ojson::object();
            for (const auto& r : records) {
                if (spec.split && axis_text(r.axes, *spec.split) != split) continue;
                if (title_values.empty()) {
                    for (const auto& a : plan.axis_names) title_values[a] = "";
                    for (const auto& [k, v] : r.axes.items()) title_values[k] = v;
                }
                const size_t row = index_of(t.row_names, key_of(r.axes, spec.rows));
                const size_t col = index_of(
                    t.col_names, spec.cols.empty() ? spec.value : key_of(r.axes, spec.cols));
                t.cells.resize(t.row_names.size());
                for (auto& line : t.cells) line.resize(std::max(line.size(), t.col_names.size()));
                const std::optional<double> v = r.metrics.get(spec.value);
                if (r.ok() && v && !std::isnan(*v)) {  // NaN: null in the record, no value
                    t.cells[row][col].values.push_back(*v);
                    t.cells[row][col].run_ids.push_back(r.run_id);
                    if (spec.aggregate == "pooled") {
                        auto ps = r.pool_stats.find(spec.value);
                        t.cells[row][col].pool_stats.push_back(ps == r.pool_stats.end()
                                                                   ? std::map<std::string, double>{}
                                                                   : ps->second);
                    }
                }
            }
            for (auto& line : t.cells) line.resize(t.col_names.size());
            t.title =
                fill_braces(spec.title, title_values, plan.file + ": table \"" + spec.title + "\"");
            t.file_stem = detail::slug(spec.split ? t.title : spec.title);
            for (const auto& r : spec.rows) t.row_header += (t.row_header.empty() ? "" : " / ") + r;
            out.push_back(std::move(t));
        }
    }
    return out;
}

std::string render_markdown(const Table& t) {
    std::ostringstream s;
    s << "### " << t.title << "\n\n| " << t.row_header;
    for (const auto& c : t.col_names) s << " | " << c;
    s << " |\n|---";
    for (size_t i = 0; i < t.col_names.size(); ++i) s << "|---:";
    s << "|\n";
    for (size_t r = 0; r < t.row_names.size(); ++r) {
        s << "| " << t.row_names[r];
        for (const auto& cell : t.cells[r]) s << " | " << format_cell(cell, *t.spec, "—");
        s << " |\n";
    }
    s << "\n_" << t.spec->value << ", " << t.spec->aggregate
      << " over runs; — = no successful run_\n";
    return s.str();
}

std::string render_csv(const Table& t) {
    std::ostringstream s;
    s << "table,split,row,col,value_name,aggregate,value,count,run_ids\n";
    for (size_t r = 0; r < t.row_names.size(); ++r)
        for (size_t c = 0; c < t.col_names.size(); ++c) {
            const TableCell& cell = t.cells[r][c];
            const double v = cell_value(cell, *t.spec);
            std::string ids;
            for (const auto& id : cell.run_ids) ids += (ids.empty() ? "" : ";") + id;
            s << csv_field(t.title) << "," << csv_field(t.split_value) << ","
              << csv_field(t.row_names[r]) << "," << csv_field(t.col_names[c]) << ","
              << csv_field(t.spec->value) << "," << t.spec->aggregate << ","
              << (std::isfinite(v) && !cell.values.empty() ? format_number(v) : "—") << ","
              << cell.values.size() << "," << ids << "\n";
        }
    return s.str();
}

std::string render_latex(const Table& t) {
    std::ostringstream s;
    s << "% Generated by pcbench report; needs \\usepackage{booktabs}\n";
    s << "\\begin{table}[t]\n\\centering\n\\caption{" << latex_escape(t.title) << "}\n";
    s << "\\begin{tabular}{l" << std::string(t.col_names.size(), 'r') << "}\n\\toprule\n";
    s << latex_escape(t.row_header);
    for (const auto& c : t.col_names) s << " & " << latex_escape(c);
    s << " \\\\\n\\midrule\n";
    for (size_t r = 0; r < t.row_names.size(); ++r) {
        s << latex_escape(t.row_names[r]);
        for (const auto& cell : t.cells[r]) s << " & " << format_cell(cell, *t.spec, "---");
        s << " \\\\\n";
    }
    s << "\\bottomrule\n\\end{tabular}\n\\end{table}\n";
    return s.str();
}

std::string write_tables(const std::string& out_dir, const std::vector<Table>& tables,
                         const std::vector<std::string>& formats) {
    namespace fs = std::filesystem;
    std::string all;
    for (const auto& f : formats)
        if (f != "md" && f != "csv" && f != "tex")
            throw Error("--format " + f + ": expected md, csv or tex");
    std::map<std::string, int> used;
    for (const auto& t : tables) {
        std::string stem = t.file_stem;
        for (int n = 2; used.count(stem); ++n) stem = t.file_stem + "_" + std::to_string(n);
        used[stem] = 1;
        const fs::path base = fs::path(out_dir) / "tables" / stem;
        const std::string md = render_markdown(t);
        all += md + "\n";
        for (const auto& f : formats) {
            if (f == "md")
                atomic_write_string(base.string() + ".md", md);
            else if (f == "csv")
                atomic_write_string(base.string() + ".csv", render_csv(t));
            else if (f == "tex")
                atomic_write_string(base.string() + ".tex", render_latex(t));
            else
                throw Error("--format " + f + ": expected md, csv or tex");
        }
    }
    return all;
}

}  // namespace pcb
