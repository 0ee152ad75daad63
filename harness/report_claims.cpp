#include "harness/report_claims.hpp"

#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>

#include "harness/labels.hpp"
#include "harness/manifest_util.hpp"

namespace pcb {

namespace {

// a's keys with b's put in. In a table without column axes a cell's col is its value label, so
// naming either names both.
CellAddress replaced(CellAddress a, const CellSelector& b, bool no_cols) {
    if (!b.split.empty()) a.split = b.split;
    if (!b.block.empty()) a.block = b.block;
    if (!b.row.empty()) a.row = b.row;
    if (!b.col.empty()) a.col = b.col;
    if (!b.value.empty()) a.value = b.value;
    if (no_cols) {
        if (!b.value.empty()) a.col = a.value;
        if (!b.col.empty()) a.value = a.col;
    }
    return a;
}

bool table_has_no_cols(const Plan& plan, const std::string& id) {
    for (const auto& t : plan.tables)
        if (t.id == id) return t.cols.empty();
    return false;
}

bool same(const CellAddress& x, const CellAddress& y) {
    return x.split == y.split && x.block == y.block && x.row == y.row && x.col == y.col &&
           x.value == y.value;
}

struct Cell {
    CellAddress at;
    double number;
    std::optional<double> reference;
    const ValueSpec* value;
};

std::vector<Cell> cells_of(const std::vector<Table>& tables, const std::string& id) {
    std::vector<Cell> out;
    for (const auto& t : tables) {
        if (t.id != id) continue;
        for (size_t r = 0; r < t.rows.size(); ++r)
            for (size_t g = 0; g < t.col_names.size(); ++g)
                for (size_t v = 0; v < t.value_count(); ++v) {
                    const TableCell& c = t.cells[r][g * t.value_count() + v];
                    out.push_back({address_of(t, r, g, v), cell_number(c, t.spec->values[v]),
                                   c.reference, &t.spec->values[v]});
                }
    }
    return out;
}

std::string list_of(const std::set<std::string>& keys) {
    std::string s;
    for (const auto& k : keys) s += (s.empty() ? "'" : ", '") + k + "'";
    return s;
}

// The first key of `s` that no cell has, with the keys there are, or "".
std::string unknown_key(const CellSelector& s, const std::vector<Cell>& cells) {
    std::set<std::string> split, block, row, col, value;
    for (const auto& c : cells) {
        split.insert(c.at.split), block.insert(c.at.block), row.insert(c.at.row);
        col.insert(c.at.col), value.insert(c.at.value);
    }
    auto check = [](const std::string& key, const std::set<std::string>& known,
                    const char* what) -> std::string {
        if (key.empty() || known.count(key)) return "";
        return std::string("no ") + what + " '" + key + "'; " + what + "s: " + list_of(known);
    };
    for (const auto& msg :
         {check(s.split, split, "split"), check(s.block, block, "block"), check(s.row, row, "row"),
          check(s.col, col, "col"), check(s.value, value, "value")})
        if (!msg.empty()) return msg;
    return "";
}

}  // namespace

void check_report_cells(const Plan& plan) {
    bool any = !plan.claims.empty();
    for (const auto& t : plan.tables) any = any || !t.references.empty();
    if (!any) return;
    std::vector<RunRecord> stubs(plan.runs.size());
    for (size_t i = 0; i < plan.runs.size(); ++i) {
        stubs[i].run_id = plan.runs[i].run_id;
        stubs[i].status = status::missing;
        stubs[i].axes = plan.runs[i].axes;
    }
    const auto tables = build_tables(plan, stubs);
    for (const auto& spec : plan.tables) {
        if (spec.references.empty()) continue;
        const auto cells = cells_of(tables, spec.id);
        std::vector<std::string> referenced(cells.size());  // the pointer of each cell's reference
        for (const auto& ref : spec.references) {
            CellSelector s{ref.split, ref.block, ref.row, ref.col, ref.value};
            const std::string msg = unknown_key(s, cells);
            if (!msg.empty()) detail::fail(plan.file, ref.pointer, msg);
            size_t named = 0;
            for (size_t i = 0; i < cells.size(); ++i) {
                if (!matches(s, cells[i].at)) continue;
                ++named;
                if (!referenced[i].empty())
                    detail::fail(plan.file, ref.pointer,
                                 "names a cell that " + referenced[i] + " already gives a number");
                referenced[i] = ref.pointer;
            }
            if (named == 0)
                detail::fail(plan.file, ref.pointer, "names no cell of table '" + spec.id + "'");
            // A split table has one such cell per split: count the cells of one split.
            std::set<std::string> splits;
            for (size_t i = 0; i < cells.size(); ++i)
                if (matches(s, cells[i].at)) splits.insert(cells[i].at.split);
            if (named > splits.size())
                detail::fail(plan.file, ref.pointer,
                             "names " + std::to_string(named) +
                                 " cells; give every key the table has more than one of "
                                 "(\"block\", \"col\", \"value\", ...)");
        }
    }
    for (const auto& c : plan.claims) {
        const auto cells = cells_of(tables, c.table);
        for (const auto& [sel, key] : {std::pair{&c.a, "/a"}, std::pair{&c.b, "/b"}}) {
            const std::string msg = unknown_key(*sel, cells);
            if (!msg.empty()) detail::fail(plan.file, c.pointer + key, msg);
        }
        const bool no_cols = table_has_no_cols(plan, c.table);
        size_t named = 0, partnered = 0;
        for (const auto& x : cells) {
            if (!matches(c.a, x.at)) continue;
            ++named;
            if (c.b.any()) continue;
            const CellAddress want = replaced(x.at, c.b, no_cols);
            partnered +=
                !same(want, x.at) && std::any_of(cells.begin(), cells.end(),
                                                 [&](const Cell& y) { return same(y.at, want); });
        }
        if (named == 0)
            detail::fail(plan.file, c.pointer + "/a", "names no cell of table '" + c.table + "'");
        if (!c.b.any() && partnered == 0)
            detail::fail(
                plan.file, c.pointer + "/b",
                "gives no cell to compare with: no cell of a has a partner with these keys");
        if (c.at_least && *c.at_least > named)
            detail::fail(plan.file, c.pointer + "/at_least",
                         "asks for " + std::to_string(*c.at_least) + " cells of the " +
                             std::to_string(named) + " that \"a\" names");
        if (c.among == "col" && no_cols)
            detail::fail(plan.file, c.pointer + "/among",
                         "table '" + c.table + "' has no column axes; use \"value\"");
    }
}

std::vector<ClaimResult> evaluate_claims(const Plan& plan, const std::vector<Table>& tables) {
    std::vector<ClaimResult> out;
    for (const auto& spec : plan.claims) {
        ClaimResult res;
        res.spec = &spec;
        const auto cells = cells_of(tables, spec.table);
        const bool no_cols = table_has_no_cols(plan, spec.table);
        for (const auto& c : cells) {
            if (!matches(spec.a, c.at)) continue;
            ClaimCheck k;
            k.at = c.at;
            k.value = c.value;
            k.ours = c.number;
            const bool ours = std::isfinite(c.number);
            if (spec.check == "below" || spec.check == "above") {
                if (spec.than) {
                    k.other = *spec.than;
                    k.other_name = format_value(ojson(*spec.than));
                    k.has_data = ours;
                } else {
                    const CellAddress want = replaced(c.at, spec.b, no_cols);
                    if (same(want, c.at)) continue;  // a cell b names itself: the reference side
                    const auto it = std::find_if(cells.begin(), cells.end(),
                                                 [&](const Cell& x) { return same(x.at, want); });
                    k.other = it == cells.end() ? std::nan("") : it->number;
                    k.other_name = !spec.b.row.empty()     ? spec.b.row
                                   : !spec.b.col.empty()   ? spec.b.col
                                   : !spec.b.value.empty() ? spec.b.value
                                   : !spec.b.block.empty() ? spec.b.block
                                                           : spec.b.split;
                    k.has_data = ours && std::isfinite(k.other);  // no partner: no data
                }
                const double other = spec.than ? k.other : spec.factor * k.other;
                k.passed = k.has_data && (spec.check == "below" ? k.ours < other : k.ours > other);
            } else if (spec.check == "lowest" || spec.check == "highest") {
                bool others = false;
                double best = spec.check == "lowest" ? INFINITY : -INFINITY;
                for (const auto& x : cells) {
                    const CellAddress& a = x.at;
                    const bool in_group =
                        a.split == c.at.split && (spec.among == "block" || a.block == c.at.block) &&
                        (spec.among == "row" || a.row == c.at.row) &&
                        (spec.among == "col" || (spec.among == "value" && no_cols) ||
                         a.col == c.at.col) &&
                        (spec.among == "value" || a.value == c.at.value);
                    if (!in_group || same(a, c.at) || !std::isfinite(x.number)) continue;
                    if (spec.check == "lowest" ? x.number < best : x.number > best) {
                        best = x.number;
                        k.other_name = spec.among == "row"     ? a.row
                                       : spec.among == "col"   ? a.col
                                       : spec.among == "block" ? a.block
                                                               : a.value;
                    }
                    others = true;
                }
                k.other = best;
                k.has_data = ours && others;
                k.passed = k.has_data && (spec.check == "lowest" ? k.ours <= best : k.ours >= best);
            } else {  // within
                k.other_name = "reference";
                k.has_data = ours && c.reference.has_value();
                if (c.reference) k.other = *c.reference;
                const double tol =
                    spec.relative ? spec.tolerance * std::fabs(k.other) : spec.tolerance;
                k.passed = k.has_data && std::fabs(k.ours - k.other) <= tol;
            }
            res.evaluated += k.has_data;
            res.without_data += !k.has_data;
            res.passed += k.passed;
            res.checks.push_back(k);
        }
        res.needed = spec.at_least ? *spec.at_least : res.evaluated;
        res.verdict = res.evaluated == 0                           ? "no data"
                      : res.passed >= res.needed && res.needed > 0 ? "holds"
                                                                   : "does not hold";
        out.push_back(std::move(res));
    }
    return out;
}

namespace {

// As the table prints the value (its decimals or digits); a plain number otherwise.
std::string num(double v, const ValueSpec* spec = nullptr) {
    if (!std::isfinite(v)) return "—";
    if (spec) return format_number_as(v, *spec);
    char buf[32];
    if (std::floor(v) == v && std::fabs(v) < 1e15)
        std::snprintf(buf, sizeof buf, "%.0f", v);
    else
        std::snprintf(buf, sizeof buf, "%.4g", v);
    return buf;
}

std::string where_text(const CellAddress& a) {
    std::string s;
    for (const auto& part :
         {a.split, a.block, a.row, a.col == a.value ? std::string() : a.col, a.value})
        if (!part.empty()) s += (s.empty() ? "" : ", ") + part;
    return s;
}

const char* relation(const ClaimSpec& s) {
    if (s.check == "below") return "<";
    if (s.check == "above") return ">";
    if (s.check == "lowest") return "≤";
    if (s.check == "highest") return "≥";
    return "≈";
}

std::string summary(const ClaimResult& r) {
    std::ostringstream s;
    if (r.evaluated == 0) {
        s << "no cell has data (" << r.checks.size() << " cell(s) named)";
        return s.str();
    }
    s << r.passed << " of " << r.evaluated << " cells";
    if (r.spec->at_least)
        s << " (needs at least " << r.needed << ")";
    else
        s << " (needs all)";
    if (r.without_data) s << "; " << r.without_data << " cell(s) without data";
    return s.str();
}

std::string check_text(const ClaimSpec& spec, const ClaimCheck& k) {
    std::ostringstream s;
    s << where_text(k.at) << ": ";
    if (!k.has_data) {
        s << "no data (ours " << num(k.ours, k.value) << ", " << k.other_name << " "
          << num(k.other, spec.than ? nullptr : k.value) << ")";
        return s.str();
    }
    s << num(k.ours, k.value) << " " << relation(spec) << " ";
    if (!spec.than && spec.factor != 1.0) s << num(spec.factor) << " × ";
    s << num(k.other, spec.than ? nullptr : k.value);
    if (spec.check == "lowest" || spec.check == "highest")
        s << " (best other: " << k.other_name << ")";
    else if (spec.check == "within")
        s << " (reference; tolerance " << num(spec.tolerance) << (spec.relative ? " relative" : "")
          << ")";
    else if (!spec.than)
        s << " (" << k.other_name << ")";
    s << (k.passed ? " ✓" : " ✗");
    return s.str();
}

}  // namespace

std::string render_claims_markdown(const std::vector<ClaimResult>& claims) {
    std::ostringstream s;
    for (const auto& r : claims) {
        s << "- **" << r.verdict << "** — " << r.spec->text;
        if (!r.spec->source.empty()) s << " (" << r.spec->source << ")";
        s << ": " << summary(r) << "; table `" << r.spec->table << "`\n";
        for (const auto& k : r.checks) s << "  - " << check_text(*r.spec, k) << "\n";
    }
    return s.str();
}

std::string render_claims_html(const std::vector<ClaimResult>& claims) {
    std::ostringstream s;
    s << "<ul class=\"claims\">\n";
    for (const auto& r : claims) {
        const std::string cls = r.verdict == "holds"     ? "holds"
                                : r.verdict == "no data" ? "nodata"
                                                         : "fails";
        s << "<li class=\"claim " << cls << "\" data-claim=\"" << html_escape(r.spec->id)
          << "\" data-verdict=\"" << html_escape(r.verdict) << "\"><details><summary><b>"
          << html_escape(r.verdict) << "</b> — " << html_escape(r.spec->text);
        if (!r.spec->source.empty()) s << " (" << html_escape(r.spec->source) << ")";
        s << ": " << html_escape(summary(r)) << "</summary>\n<ul>";
        for (const auto& k : r.checks)
            s << "<li>" << html_escape(check_text(*r.spec, k)) << "</li>";
        s << "</ul></details></li>\n";
    }
    s << "</ul>\n";
    return s.str();
}

}  // namespace pcb
