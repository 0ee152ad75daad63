#include "harness/tables.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <numeric>
#include <sstream>
#include <unordered_map>

#include "core/error.hpp"
#include "core/fs.hpp"
#include "core/registry.hpp"
#include "harness/collect.hpp"
#include "harness/labels.hpp"
#include "harness/specs.hpp"

namespace pcb {

double aggregate(const std::string& how, std::vector<double> v) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    if (how == "count" || how == "n") return static_cast<double>(v.size());
    if (how == "sum") return std::accumulate(v.begin(), v.end(), 0.0);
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

std::string axis_text(const ojson& axes, const std::string& name) {
    auto it = axes.find(name);
    return it == axes.end() || it->is_null() ? std::string() : format_value(*it);
}

size_t index_of(std::vector<std::string>& list, const std::string& key) {
    auto it = std::find(list.begin(), list.end(), key);
    if (it != list.end()) return static_cast<size_t>(it - list.begin());
    list.push_back(key);
    return list.size() - 1;
}

bool text_number(const std::string& s, double& out) {
    if (s.empty()) return false;
    char* end = nullptr;
    out = std::strtod(s.c_str(), &end);
    return !*end && std::isfinite(out);
}

std::string format_number_as(double v, const ValueSpec& spec) {
    char buf[64];
    if (spec.decimals >= 0)
        std::snprintf(buf, sizeof buf, "%.*f", spec.decimals, v);
    else if (std::floor(v) == v && std::fabs(v) < 1e15)
        std::snprintf(buf, sizeof buf, "%.0f", v);
    else
        std::snprintf(buf, sizeof buf, "%.*g", spec.digits, v);
    return buf;
}

bool matches(const CellSelector& s, const CellAddress& a) {
    return (s.split.empty() || s.split == a.split) && (s.block.empty() || s.block == a.block) &&
           (s.row.empty() || s.row == a.row) && (s.col.empty() || s.col == a.col) &&
           (s.value.empty() || s.value == a.value);
}

std::optional<double> record_value(const RunRecord& r, const std::string& name) {
    if (name.rfind("counts.", 0) == 0) return r.counts.get(name.substr(7));
    if (name.rfind("timings_s.", 0) == 0) return r.timings_s.get(name.substr(10));
    return r.metrics.get(name);
}

namespace {

bool compare_number(const std::string& op, double a, double b) {
    if (op == "==") return a == b;
    if (op == "!=") return a != b;
    if (op == "<") return a < b;
    if (op == "<=") return a <= b;
    if (op == ">") return a > b;
    return a >= b;  // ">="
}

// An axis value equals an operand: numerically when both are numbers, else as text ("0.05" and
// 0.05 are equal: a tag filled from a parameter is text).
bool same_scalar(const ojson& axis, const ojson& operand) {
    if (axis.is_number() && operand.is_number()) return axis.get<double>() == operand.get<double>();
    const std::string a = format_value(axis);
    const std::string b = operand.is_string() ? operand.get<std::string>() : format_value(operand);
    if (a == b) return true;
    double x = 0, y = 0;
    return text_number(a, x) && text_number(b, y) && x == y;
}

bool passes_one(const RecordFilter& f, const RunRecord& r) {
    if (f.on_axis) {
        auto it = r.axes.find(f.name);
        if (it == r.axes.end() || it->is_null()) return f.op == "!=";
        if (f.op == "in") {
            for (const auto& x : f.operand)
                if (same_scalar(*it, x)) return true;
            return false;
        }
        if (f.op == "==") return same_scalar(*it, f.operand);
        if (f.op == "!=") return !same_scalar(*it, f.operand);
        double x = 0;  // a number, or text that is one (a tag filled from a parameter)
        if (it->is_number())
            x = it->get<double>();
        else if (!it->is_string() || !text_number(it->get<std::string>(), x))
            return false;
        return compare_number(f.op, x, f.operand.get<double>());
    }
    const std::optional<double> v = record_value(r, f.name);
    if (!v || std::isnan(*v)) return false;
    if (f.op == "in") {
        for (const auto& x : f.operand)
            if (x.is_number() && x.get<double>() == *v) return true;
        return false;
    }
    return compare_number(f.op, *v, f.operand.get<double>());
}

}  // namespace

bool passes(const std::vector<RecordFilter>& filters, const RunRecord& r) {
    for (const auto& f : filters)
        if (!passes_one(f, r)) return false;
    return true;
}

double cell_stat(const TableCell& cell, const std::string& stat, const ValueSpec& value) {
    if (stat == "pooled") {
        const MetricOutput* out = Registry::get().output_for(value.value);
        if (!out || !out->pool || cell.pool_stats.empty()) return std::nan("");
        for (const auto& st : cell.pool_stats)  // a run without them: no pooled value, not a part
            if (st.empty()) return std::nan("");
        return out->pool(cell.pool_stats) * value.scale;
    }
    return aggregate(stat, cell.values);
}

double cell_number(const TableCell& cell, const ValueSpec& value) {
    if (cell.values.empty()) return std::nan("");
    return cell_stat(cell, value.stats.front(), value);
}

namespace {

std::vector<std::string> keys_of(const ojson& axes, const std::vector<std::string>& names) {
    std::vector<std::string> k;
    for (const auto& n : names) k.push_back(axis_text(axes, n));
    return k;
}

std::string joined(const std::vector<std::string>& keys, const std::string& none) {
    std::string k;
    for (size_t i = 0; i < keys.size(); ++i) k += (i ? " / " : "") + keys[i];
    return keys.empty() ? none : k;
}

}  // namespace

std::string cell_text(const TableCell& c, const ValueSpec& value, const std::string& empty) {
    const double first = cell_number(c, value);
    if (!std::isfinite(first)) return empty;
    std::string out;
    size_t pos = 0;
    for (size_t open = value.cell.find('{'); open != std::string::npos;
         open = value.cell.find('{', pos)) {
        const size_t close = value.cell.find('}', open);
        out += value.cell.substr(pos, open - pos);
        const std::string stat = value.cell.substr(open + 1, close - open - 1);
        const double v = cell_stat(c, stat, value);
        if (!std::isfinite(v))
            out += empty;
        else if (stat == "n")
            out += std::to_string(c.values.size());
        else
            out += format_number_as(v, value);
        pos = close + 1;
    }
    out += value.cell.substr(pos);
    if (c.reference) {
        const double d = first - *c.reference;
        out += " (" + format_number_as(*c.reference, value) + ", " + (d >= 0 ? "+" : "-") +
               format_number_as(std::fabs(d), value) + ")";
    }
    return out;
}

namespace {

// Keys in first-seen order with a hash index (a table of 10^4 rows must not search a list).
struct Seen {
    std::vector<std::string> keys;
    std::unordered_map<std::string, size_t> pos;
    size_t add(const std::string& key) {
        const auto [it, fresh] = pos.emplace(key, keys.size());
        if (fresh) keys.push_back(key);
        return it->second;
    }
};

struct Layout {
    Seen splits;
    // Per split: blocks, rows and columns in first-seen order of the plan's runs.
    struct Part {
        Seen blocks;
        std::vector<std::string> block_titles;
        std::vector<Seen> block_rows;  // row keys (joined) per block
        std::vector<std::vector<std::vector<std::string>>> block_row_keys;
        Seen cols;
        std::vector<std::vector<std::string>> col_keys;
        ojson title_values;
    };
    std::vector<Part> parts;
    struct At {  // where each record goes
        bool in = false;
        size_t split = 0, block = 0, row = 0, col = 0;  // row: within its block
    };
    std::vector<At> at;
};

std::vector<RecordFilter> axis_filters(const std::vector<RecordFilter>& all) {
    std::vector<RecordFilter> out;
    for (const auto& f : all)
        if (f.on_axis) out.push_back(f);
    return out;
}

Layout layout_of(const Plan& plan, const TableSpec& spec, const std::vector<RunRecord>& records) {
    Layout L;
    L.at.resize(records.size());
    const auto on_axes = axis_filters(spec.where);
    const std::string where = plan.file + ": table \"" + spec.title + "\"";
    for (size_t i = 0; i < records.size(); ++i) {
        const RunRecord& r = records[i];
        if (!passes(on_axes, r)) continue;
        Layout::At& at = L.at[i];
        at.in = true;
        at.split = L.splits.add(spec.split ? axis_text(r.axes, *spec.split) : "");
        if (at.split == L.parts.size()) {
            L.parts.emplace_back();
            ojson tv = ojson::object();
            for (const auto& a : plan.axis_names) tv[a] = "";
            for (const auto& [k, v] : r.axes.items()) tv[k] = v;
            L.parts[at.split].title_values = tv;
        }
        auto& P = L.parts[at.split];
        const auto bkeys = keys_of(r.axes, spec.blocks);
        at.block = P.blocks.add(joined(bkeys, ""));
        if (at.block == P.block_titles.size()) {
            ojson bv = ojson::object();
            for (size_t k = 0; k < spec.blocks.size(); ++k) bv[spec.blocks[k]] = bkeys[k];
            P.block_titles.push_back(
                spec.blocks.empty() ? "" : fill_braces(spec.block_title, bv, where));
            P.block_rows.emplace_back();
            P.block_row_keys.emplace_back();
        }
        const auto rkeys = keys_of(r.axes, spec.rows);
        at.row = P.block_rows[at.block].add(joined(rkeys, "all"));
        if (at.row == P.block_row_keys[at.block].size())
            P.block_row_keys[at.block].push_back(rkeys);
        const auto ckeys = keys_of(r.axes, spec.cols);
        at.col = P.cols.add(joined(ckeys, ""));
        if (at.col == P.col_keys.size()) P.col_keys.push_back(ckeys);
    }
    return L;
}

}  // namespace

std::vector<Table> build_tables(const Plan& plan, const std::vector<RunRecord>& records) {
    std::vector<Table> out;
    for (const auto& spec : plan.tables) {
        const Layout L = layout_of(plan, spec, records);
        const size_t first = out.size();
        std::vector<std::vector<size_t>> block_start(L.parts.size());  // first row of each block
        for (size_t s = 0; s < L.parts.size(); ++s) {
            const auto& P = L.parts[s];
            Table t;
            t.spec = &spec;
            t.id = spec.id;
            t.split_value = L.splits.keys[s];
            t.block_keys = P.blocks.keys;
            t.block_titles = P.block_titles;
            for (size_t b = 0; b < P.block_rows.size(); ++b) {
                block_start[s].push_back(t.rows.size());
                for (size_t i = 0; i < P.block_rows[b].keys.size(); ++i)
                    t.rows.push_back({b, P.block_row_keys[b][i], P.block_rows[b].keys[i]});
            }
            t.col_keys = P.col_keys;
            t.col_names = P.cols.keys;
            t.cells.assign(t.rows.size(),
                           std::vector<TableCell>(t.col_names.size() * spec.values.size()));
            t.title = fill_braces(spec.title, P.title_values,
                                  plan.file + ": table \"" + spec.title + "\"");
            t.file_stem =
                !spec.file.empty()
                    ? (spec.split ? spec.file + "_" + detail::slug(t.split_value) : spec.file)
                    : detail::slug(spec.split ? t.title : spec.title);
            out.push_back(std::move(t));
        }
        // Cells: each ok run that passes the filters, at the place the layout gave it.
        for (size_t i = 0; i < records.size(); ++i) {
            const RunRecord& r = records[i];
            const Layout::At& at = L.at[i];
            if (!at.in || !r.ok() || !passes(spec.where, r)) continue;
            Table& t = out[first + at.split];
            const size_t row = block_start[at.split][at.block] + at.row;
            const size_t group = at.col;
            for (size_t v = 0; v < spec.values.size(); ++v) {
                const ValueSpec& vs = spec.values[v];
                const std::optional<double> x = record_value(r, vs.value);
                if (!x || std::isnan(*x) || !passes(vs.where, r)) continue;  // NaN: no value
                TableCell& c = t.cells[row][group * spec.values.size() + v];
                c.values.push_back(*x * vs.scale);
                c.run_ids.push_back(r.run_id);
                if (std::find(vs.stats.begin(), vs.stats.end(), "pooled") != vs.stats.end()) {
                    auto ps = r.pool_stats.find(vs.value);
                    c.pool_stats.push_back(
                        ps == r.pool_stats.end() ? std::map<std::string, double>{} : ps->second);
                }
            }
        }
        // References: the paper's numbers beside their cells.
        for (const auto& ref : spec.references)
            for (size_t ti = first; ti < out.size(); ++ti) {
                Table& t = out[ti];
                for (size_t r = 0; r < t.rows.size(); ++r)
                    for (size_t g = 0; g < t.col_names.size(); ++g)
                        for (size_t v = 0; v < spec.values.size(); ++v) {
                            if (matches({ref.split, ref.block, ref.row, ref.col, ref.value},
                                        address_of(t, r, g, v)))
                                t.cells[r][g * spec.values.size() + v].reference = ref.number;
                        }
            }
    }
    return out;
}

CellAddress address_of(const Table& t, size_t row, size_t group, size_t value) {
    const ValueSpec& v = t.spec->values[value];
    return {t.split_value, t.block_keys[t.rows[row].block], t.rows[row].key,
            t.spec->cols.empty() ? v.label : t.col_names[group], v.label};
}

namespace {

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

namespace {

// Header levels of the value columns: one per column axis, then the value labels when the table
// has several values (or no column axis). levels[i][c], c = group * values + value.
std::vector<std::vector<std::string>> header_levels(const Table& t) {
    const size_t nv = t.value_count(), naxes = t.spec->cols.size();
    std::vector<std::vector<std::string>> levels;
    for (size_t i = 0; i < naxes; ++i) {
        levels.emplace_back();
        for (size_t g = 0; g < t.col_keys.size(); ++g)
            for (size_t v = 0; v < nv; ++v) levels.back().push_back(t.col_keys[g][i]);
    }
    if (nv > 1 || naxes == 0) {
        levels.emplace_back();
        for (size_t g = 0; g < t.col_keys.size(); ++g)
            for (size_t v = 0; v < nv; ++v) levels.back().push_back(t.spec->values[v].label);
    }
    return levels;
}

// Whether column c continues the span of c - 1 at level i (same labels at levels 0..i).
bool continues(const std::vector<std::vector<std::string>>& levels, size_t i, size_t c) {
    if (c == 0) return false;
    for (size_t j = 0; j <= i; ++j)
        if (levels[j][c] != levels[j][c - 1]) return false;
    return true;
}

size_t span_of(const std::vector<std::vector<std::string>>& levels, size_t i, size_t c) {
    size_t n = 1;
    while (c + n < levels[i].size() && continues(levels, i, c + n)) ++n;
    return n;
}

std::string filter_text(const std::vector<RecordFilter>& filters) {
    std::string s;
    for (const auto& f : filters) {
        std::string operand =
            f.operand.is_string() ? f.operand.get<std::string>() : f.operand.dump();
        s += (s.empty() ? "" : ", ") + f.name + " " + (f.op == "==" ? "=" : f.op) + " " + operand;
    }
    return s;
}

std::string scale_text(double scale) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%g", scale);
    return buf;
}

std::string footer_text(const Table& t) {
    const TableSpec& spec = *t.spec;
    std::string s;
    if (spec.legacy) {
        const std::string& st = spec.values[0].stats[0];
        s = spec.values[0].value + ", " + (st == "n" ? std::string("count") : st) +
            " over runs; — = no successful run";
    } else {
        for (const auto& v : spec.values) {
            s += (s.empty() ? "" : "; ") +
                 (v.label == v.value ? v.value : v.label + ": " + v.value) +
                 (v.scale != 1 ? " × " + scale_text(v.scale) : "") + " " + v.cell;
            const auto own = filter_text(v.where);
            if (!own.empty()) s += " where " + own;
        }
        s += " over the ok runs";
        const auto common = filter_text(spec.where);
        if (!common.empty()) s += " where " + common;
        s += "; — = no run";
    }
    if (!spec.references.empty()) s += "; (x, ±d): " + spec.reference_source + " x, ours − it d";
    return s;
}

std::string latex_cell(const std::string& text) {
    std::string e = latex_escape(text);
    for (const auto& [from, to] : std::vector<std::pair<std::string, std::string>>{
             {"±", "$\\pm$"}, {"—", "---"}, {"−", "$-$"}, {"°", "$^\\circ$"}, {"σ", "$\\sigma$"}}) {
        for (size_t at = e.find(from); at != std::string::npos; at = e.find(from, at + to.size()))
            e.replace(at, from.size(), to);
    }
    return e;
}

}  // namespace

namespace {
// A '|' in a key, label or cell would end a Markdown cell.
std::string md_escape(const std::string& text) {
    std::string out;
    for (char c : text) out += c == '|' ? std::string("\\|") : std::string(1, c);
    return out;
}
}  // namespace

std::string render_markdown(const Table& t) {
    const auto levels = header_levels(t);
    const size_t nrow_axes = std::max<size_t>(t.spec->rows.size(), 1);
    std::ostringstream s;
    s << "### " << t.title << "\n\n|";
    for (size_t i = 0; i < nrow_axes; ++i)
        s << " " << md_escape(i < t.spec->rows.size() ? t.spec->rows[i] : "") << " |";
    for (size_t c = 0; c < levels[0].size(); ++c)
        s << " " << (continues(levels, 0, c) ? "" : md_escape(levels[0][c])) << " |";
    s << "\n|";
    for (size_t i = 0; i < nrow_axes; ++i) s << "---|";
    for (size_t c = 0; c < levels[0].size(); ++c) s << "---:|";
    s << "\n";
    for (size_t i = 1; i < levels.size(); ++i) {
        s << "|";
        for (size_t k = 0; k < nrow_axes; ++k) s << " |";
        for (size_t c = 0; c < levels[i].size(); ++c)
            s << " " << (continues(levels, i, c) ? "" : "**" + md_escape(levels[i][c]) + "**")
              << " |";
        s << "\n";
    }
    const size_t ncols = levels[0].size();
    for (size_t r = 0; r < t.rows.size(); ++r) {
        const TableRow& row = t.rows[r];
        if (!t.spec->blocks.empty() && (r == 0 || t.rows[r - 1].block != row.block)) {
            s << "| **" << md_escape(t.block_titles[row.block]) << "** |";
            for (size_t k = 1; k < nrow_axes + ncols; ++k) s << " |";
            s << "\n";
        }
        s << "|";
        for (size_t k = 0; k < nrow_axes; ++k)
            s << " " << md_escape(k < row.keys.size() ? row.keys[k] : row.key) << " |";
        for (size_t c = 0; c < ncols; ++c)
            s << " "
              << md_escape(cell_text(t.cells[r][c], t.spec->values[c % t.value_count()], "—"))
              << " |";
        s << "\n";
    }
    s << "\n_" << footer_text(t) << "_\n";
    if (!t.spec->note.empty()) s << "\n" << t.spec->note << "\n";
    return s.str();
}

std::string render_csv(const Table& t) {
    const TableSpec& spec = *t.spec;
    std::ostringstream s;
    s << "table,split,block";
    for (const auto& a : spec.rows) s << "," << csv_field("row:" + a);
    for (const auto& a : spec.cols) s << "," << csv_field("col:" + a);
    s << ",value,value_name,statistic,number,n,reference,difference,run_ids\n";
    for (size_t r = 0; r < t.rows.size(); ++r)
        for (size_t g = 0; g < t.col_names.size(); ++g)
            for (size_t v = 0; v < spec.values.size(); ++v) {
                const ValueSpec& vs = spec.values[v];
                const TableCell& cell = t.cells[r][g * spec.values.size() + v];
                std::string ids;
                for (const auto& id : cell.run_ids) ids += (ids.empty() ? "" : ";") + id;
                for (size_t k = 0; k < vs.stats.size(); ++k) {
                    const double x =
                        cell.values.empty() ? std::nan("") : cell_stat(cell, vs.stats[k], vs);
                    s << csv_field(t.title) << "," << csv_field(t.split_value) << ","
                      << csv_field(t.block_keys[t.rows[r].block]);
                    for (const auto& key : t.rows[r].keys) s << "," << csv_field(key);
                    for (const auto& key : t.col_keys[g]) s << "," << csv_field(key);
                    s << "," << csv_field(vs.label) << "," << csv_field(vs.value) << ","
                      << vs.stats[k] << "," << (std::isfinite(x) ? format_number(x) : "") << ","
                      << cell.values.size() << ",";
                    if (cell.reference && k == 0) {
                        s << format_number(*cell.reference) << ",";
                        if (std::isfinite(x)) s << format_number(x - *cell.reference);
                    } else {
                        s << ",";
                    }
                    s << "," << ids << "\n";
                }
            }
    return s.str();
}

std::string render_latex(const Table& t) {
    const auto levels = header_levels(t);
    const size_t nrow_axes = std::max<size_t>(t.spec->rows.size(), 1);
    const size_t ncols = levels[0].size();
    std::ostringstream s;
    s << "% Generated by pcbench report; needs \\usepackage{booktabs}\n";
    s << "\\begin{table}[t]\n\\centering\n\\caption{" << latex_cell(t.title) << "}\n";
    s << "\\begin{tabular}{" << std::string(nrow_axes, 'l') << std::string(ncols, 'r')
      << "}\n\\toprule\n";
    for (size_t i = 0; i < levels.size(); ++i) {
        const bool last = i + 1 == levels.size();
        for (size_t k = 0; k < nrow_axes; ++k)
            s << (k ? " & " : "")
              << (last && k < t.spec->rows.size() ? latex_cell(t.spec->rows[k]) : "");
        std::string rules;
        for (size_t c = 0; c < ncols; c += span_of(levels, i, c)) {
            const size_t n = span_of(levels, i, c);
            if (n == 1)
                s << " & " << latex_cell(levels[i][c]);
            else
                s << " & \\multicolumn{" << n << "}{c}{" << latex_cell(levels[i][c]) << "}";
            if (!last)
                rules += "\\cmidrule(lr){" + std::to_string(nrow_axes + c + 1) + "-" +
                         std::to_string(nrow_axes + c + n) + "}";
        }
        s << " \\\\\n";
        if (!rules.empty()) s << rules << "\n";
    }
    s << "\\midrule\n";
    for (size_t r = 0; r < t.rows.size(); ++r) {
        const TableRow& row = t.rows[r];
        if (!t.spec->blocks.empty() && (r == 0 || t.rows[r - 1].block != row.block)) {
            if (r) s << "\\midrule\n";
            s << "\\multicolumn{" << nrow_axes + ncols << "}{l}{\\emph{"
              << latex_cell(t.block_titles[row.block]) << "}} \\\\\n";
        }
        for (size_t k = 0; k < nrow_axes; ++k)
            s << (k ? " & " : "") << latex_cell(k < row.keys.size() ? row.keys[k] : row.key);
        for (size_t c = 0; c < ncols; ++c)
            s << " & "
              << latex_cell(cell_text(t.cells[r][c], t.spec->values[c % t.value_count()], "—"));
        s << " \\\\\n";
    }
    s << "\\bottomrule\n\\end{tabular}\n\\end{table}\n";
    return s.str();
}

std::string html_escape(const std::string& in) {
    std::string out;
    for (char c : in) {
        switch (c) {
            case '&':
                out += "&amp;";
                break;
            case '<':
                out += "&lt;";
                break;
            case '>':
                out += "&gt;";
                break;
            case '"':
                out += "&quot;";
                break;
            case '\'':
                out += "&#39;";
                break;
            default:
                out += c;
        }
    }
    return out;
}

std::string render_html(const Table& t) {
    const auto levels = header_levels(t);
    const size_t nrow_axes = std::max<size_t>(t.spec->rows.size(), 1);
    const size_t ncols = levels[0].size();
    std::ostringstream s;
    s << "<table class=\"pcb-table\" data-table=\"" << html_escape(t.id) << "\" data-split=\""
      << html_escape(t.split_value) << "\">\n<caption>" << html_escape(t.title)
      << "</caption>\n<thead>\n";
    for (size_t i = 0; i < levels.size(); ++i) {
        s << "<tr>";
        if (i == 0)
            for (size_t k = 0; k < nrow_axes; ++k)
                s << "<th scope=\"col\" rowspan=\"" << levels.size() << "\">"
                  << html_escape(k < t.spec->rows.size() ? t.spec->rows[k] : "") << "</th>";
        for (size_t c = 0; c < ncols; c += span_of(levels, i, c))
            s << "<th scope=\"col\" colspan=\"" << span_of(levels, i, c) << "\">"
              << html_escape(levels[i][c]) << "</th>";
        s << "</tr>\n";
    }
    s << "</thead>\n<tbody>\n";
    for (size_t r = 0; r < t.rows.size(); ++r) {
        const TableRow& row = t.rows[r];
        if (!t.spec->blocks.empty() && (r == 0 || t.rows[r - 1].block != row.block))
            s << "<tr class=\"block\"><th colspan=\"" << nrow_axes + ncols << "\">"
              << html_escape(t.block_titles[row.block]) << "</th></tr>\n";
        s << "<tr>";
        for (size_t k = 0; k < nrow_axes; ++k)
            s << "<th scope=\"row\">" << html_escape(k < row.keys.size() ? row.keys[k] : row.key)
              << "</th>";
        for (size_t c = 0; c < ncols; ++c) {
            const size_t g = c / t.value_count(), v = c % t.value_count();
            const CellAddress a = address_of(t, r, g, v);
            const TableCell& cell = t.cells[r][c];
            const double x = cell_number(cell, t.spec->values[v]);
            s << "<td data-block=\"" << html_escape(a.block) << "\" data-row=\""
              << html_escape(a.row) << "\" data-col=\"" << html_escape(a.col) << "\" data-value=\""
              << html_escape(a.value) << "\" data-n=\"" << cell.values.size() << "\""
              << (std::isfinite(x) ? " data-number=\"" + format_number(x) + "\"" : std::string())
              << " title=\"" << cell.values.size() << " run(s)\">"
              << html_escape(cell_text(cell, t.spec->values[v], "—")) << "</td>";
        }
        s << "</tr>\n";
    }
    s << "</tbody>\n</table>\n<p class=\"note\">" << html_escape(footer_text(t)) << "</p>\n";
    if (!t.spec->note.empty()) s << "<p class=\"note\">" << html_escape(t.spec->note) << "</p>\n";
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
            else  // "tex" (checked above)
                atomic_write_string(base.string() + ".tex", render_latex(t));
        }
    }
    // The folder is the report's own: a table the manifest no longer declares (a renamed title,
    // a removed table) would otherwise stay beside the current ones and be copied with them.
    const fs::path dir = fs::path(out_dir) / "tables";
    std::error_code ec;
    if (fs::is_directory(dir, ec))
        for (const auto& e : fs::directory_iterator(dir, ec)) {
            const std::string ext = e.path().extension().string();
            if ((ext == ".md" || ext == ".csv" || ext == ".tex") &&
                !used.count(e.path().stem().string()))
                fs::remove(e.path(), ec);
        }
    return all;
}

}  // namespace pcb
