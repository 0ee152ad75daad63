#include "harness/specs.hpp"

#include <algorithm>
#include <cmath>
#include <set>

#include "harness/manifest_util.hpp"

namespace pcb::detail {

namespace {

const std::vector<std::string> kAggregates = {"mean", "median", "min",   "max",
                                              "std",  "count",  "pooled"};

std::string list(const std::vector<std::string>& v) {
    std::string s;
    for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
    return s;
}

void check_axis(const Plan& plan, const std::string& axis, const std::string& file,
                const std::string& p) {
    if (std::find(plan.axis_names.begin(), plan.axis_names.end(), axis) == plan.axis_names.end())
        fail(file, p, "no axis named '" + axis + "'; axes: " + list(plan.axis_names));
}

std::string get_string(const ojson& t, const std::string& key, const std::string& file,
                       const std::string& p, bool required, const std::string& fallback = "") {
    if (!t.contains(key)) {
        if (required) fail(file, p + "/" + key, "missing; expected a string");
        return fallback;
    }
    if (!t[key].is_string()) fail(file, p + "/" + key, "expected a string, got " + t[key].dump());
    return t[key].get<std::string>();
}

std::vector<std::string> get_axes(const Plan& plan, const ojson& t, const std::string& key,
                                  const std::string& file, const std::string& p) {
    std::vector<std::string> out;
    if (!t.contains(key)) return out;
    const ojson& v = t[key];
    if (v.is_string()) {
        check_axis(plan, v.get<std::string>(), file, p + "/" + key);
        return {v.get<std::string>()};
    }
    if (!v.is_array()) fail(file, p + "/" + key, "expected an axis name or a list of axis names");
    for (size_t i = 0; i < v.size(); ++i) {
        const std::string q = p + "/" + key + "/" + std::to_string(i);
        if (!v[i].is_string()) fail(file, q, "expected an axis name (a string)");
        check_axis(plan, v[i].get<std::string>(), file, q);
        out.push_back(v[i].get<std::string>());
    }
    return out;
}

// A value a table or plot can show: a metric value one of the plan's metrics reports,
// "counts.<name>" (a stage's or the dataset's count; names depend on the methods, so any) or
// "timings_s.<dataset|metrics|stage>".
void check_value_name(const Plan& plan, const std::string& value, const std::string& file,
                      const std::string& p) {
    if (plan_reports(plan, value)) return;
    if (value.rfind("counts.", 0) == 0 && value.size() > 7) return;
    if (value.rfind("timings_s.", 0) == 0) {
        const std::string t = value.substr(10);
        if (t == "dataset" || t == "metrics" ||
            std::find(plan.stage_names.begin(), plan.stage_names.end(), t) !=
                plan.stage_names.end())
            return;
        fail(
            file, p,
            "no timing '" + value + "'; timings_s.dataset, timings_s.metrics or timings_s.<stage>");
    }
    std::vector<std::string> names;
    for (const auto& m : plan.metrics)
        for (const auto& o : m.info->outputs) names.push_back(o.name);
    fail(file, p,
         "no metric of /metrics reports '" + value + "'; reported: " + list(names) +
             " (or counts.<name>, timings_s.<stage>)");
}

const std::vector<std::string> kStats = {"mean", "median", "min", "max",
                                         "std",  "n",      "sum", "pooled"};

// Statistics named in braces in a cell format: "{mean} ± {std}".
std::vector<std::string> cell_stats(const std::string& cell, const std::string& value,
                                    const std::string& file, const std::string& p) {
    std::vector<std::string> out;
    for (size_t open = cell.find('{'); open != std::string::npos; open = cell.find('{', open + 1)) {
        const size_t close = cell.find('}', open);
        if (close == std::string::npos) fail(file, p, "unclosed '{' in \"" + cell + "\"");
        const std::string st = cell.substr(open + 1, close - open - 1);
        if (std::find(kStats.begin(), kStats.end(), st) == kStats.end())
            fail(file, p, "unknown statistic {" + st + "}; expected one of {" + list(kStats) + "}");
        if (st == "pooled") {
            const MetricOutput* o = Registry::get().output_for(value);
            if (!o || !o->pool)
                fail(file, p, "'" + value + "' has no pooled form; use {mean}, {median}, ...");
        }
        out.push_back(st);
    }
    if (out.empty()) fail(file, p, "names no statistic; e.g. \"{mean}\" or \"{mean} ± {std}\"");
    return out;
}

// "where": {"name": scalar | {"op": operand, ...}}.
std::vector<RecordFilter> read_where(const Plan& plan, const ojson& t, const std::string& file,
                                     const std::string& p) {
    std::vector<RecordFilter> out;
    if (!t.contains("where")) return out;
    const ojson& w = t["where"];
    const std::string wp = p + "/where";
    if (!w.is_object()) fail(file, wp, "expected an object {\"axis or value\": condition}");
    for (const auto& item : w.items()) {
        const std::string name = item.key();  // not a structured binding: the lambda below uses it
        const ojson& cond = item.value();
        const std::string np = wp + "/" + pointer_token(name);
        RecordFilter f;
        f.name = name;
        f.on_axis = std::find(plan.axis_names.begin(), plan.axis_names.end(), name) !=
                    plan.axis_names.end();
        if (!f.on_axis) {
            try {
                check_value_name(plan, name, file, np);
            } catch (const ManifestError&) {
                fail(file, np,
                     "'" + name +
                         "' is neither an axis nor a value; axes: " + list(plan.axis_names));
            }
        }
        auto add = [&](const std::string& op, const ojson& v, const std::string& q) {
            const bool order = op == "<" || op == "<=" || op == ">" || op == ">=";
            if (op == "in") {
                if (!v.is_array() || v.empty()) fail(file, q, "expected a non-empty list");
                for (const auto& x : v)
                    if (x.is_structured() || x.is_null())
                        fail(file, q, "expected a list of scalars");
            } else if (order ? !v.is_number() : (v.is_structured() || v.is_null())) {
                fail(file, q, order ? "expected a number" : "expected a number, string or boolean");
            }
            if (!f.on_axis && !v.is_number() && op != "in")
                fail(file, q, "'" + name + "' is a value: compare it with a number");
            if (!f.on_axis && op == "in")
                for (const auto& x : v)
                    if (!x.is_number())
                        fail(file, q, "'" + name + "' is a value: expected a list of numbers");
            RecordFilter g = f;
            g.op = op, g.operand = v, g.pointer = q;
            out.push_back(g);
        };
        if (cond.is_object()) {
            if (cond.empty()) fail(file, np, "expected at least one condition");
            for (const auto& [op, v] : cond.items()) {
                static const std::vector<std::string> ops = {
                    "==", "!=", "<", "<=", ">", ">=", "in"};
                if (std::find(ops.begin(), ops.end(), op) == ops.end())
                    fail(file, np + "/" + pointer_token(op),
                         "unknown comparison '" + op + "'; expected one of " + list(ops));
                add(op, v, np + "/" + pointer_token(op));
            }
        } else {
            add("==", cond, np);
        }
    }
    return out;
}

int get_int(const ojson& t, const std::string& key, const std::string& file, const std::string& p,
            int lo, int hi, int fallback) {
    if (!t.contains(key)) return fallback;
    if (!t[key].is_number_integer() || t[key].get<int64_t>() < lo || t[key].get<int64_t>() > hi)
        fail(file, p + "/" + key,
             "expected an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
    return t[key].get<int>();
}

double get_number(const ojson& t, const std::string& key, const std::string& file,
                  const std::string& p, double fallback) {
    if (!t.contains(key)) return fallback;
    if (!t[key].is_number() || !std::isfinite(t[key].get<double>()))
        fail(file, p + "/" + key, "expected a finite number");
    return t[key].get<double>();
}

std::string get_aggregate(const ojson& t, const std::string& file, const std::string& p) {
    const std::string a = get_string(t, "aggregate", file, p, false, "mean");
    if (std::find(kAggregates.begin(), kAggregates.end(), a) == kAggregates.end())
        fail(file, p + "/aggregate",
             "expected one of " + list(kAggregates) + ", got \"" + a + "\"");
    return a;
}

bool get_bool(const ojson& t, const std::string& key, const std::string& file,
              const std::string& p) {
    if (!t.contains(key)) return false;
    if (!t[key].is_boolean()) fail(file, p + "/" + key, "expected true or false");
    return t[key].get<bool>();
}

void check_braces(const Plan& plan, const std::string& text, const std::string& file,
                  const std::string& p) {
    for (size_t open = text.find('{'); open != std::string::npos; open = text.find('{', open + 1)) {
        const size_t close = text.find('}', open);
        if (close == std::string::npos) fail(file, p, "unclosed '{'");
        check_axis(plan, text.substr(open + 1, close - open - 1), file, p);
    }
}

// `tp`: the table's pointer (its "cell", "digits", "decimals" and "scale" apply to every value).
ValueSpec read_value(const Plan& plan, const ojson& v, const ojson& table, const std::string& file,
                     const std::string& p, const std::string& tp) {
    ValueSpec s;
    if (v.is_string()) {
        s.value = v.get<std::string>();
    } else {
        check_keys(v, {"value", "label", "cell", "where", "digits", "decimals", "scale"}, file, p);
        s.value = get_string(v, "value", file, p, true);
    }
    check_value_name(plan, s.value, file, p + (v.is_string() ? "" : "/value"));
    const ojson none = ojson::object();
    const ojson& own = v.is_object() ? v : none;
    s.label = get_string(own, "label", file, p, false, s.value);
    // The value's own keys, else the table's.
    const bool own_cell = own.contains("cell");
    s.cell = get_string(own_cell ? own : table, "cell", file, own_cell ? p : tp, false, "{mean}");
    s.stats = cell_stats(s.cell, s.value, file, (own_cell ? p : tp) + "/cell");
    s.where = read_where(plan, own, file, p);
    const bool own_digits = own.contains("digits"), own_dec = own.contains("decimals");
    s.digits = get_int(own_digits ? own : table, "digits", file, own_digits ? p : tp, 1, 17, 4);
    s.decimals = get_int(own_dec ? own : table, "decimals", file, own_dec ? p : tp, 0, 17, -1);
    s.scale = get_number(own, "scale", file, p, get_number(table, "scale", file, tp, 1.0));
    return s;
}

TableSpec read_table(const Plan& plan, const ojson& t, const std::string& file,
                     const std::string& p) {
    check_keys(
        t,
        {"id", "title", "rows", "cols", "blocks", "block_title", "value", "values", "aggregate",
         "cell", "where", "split", "digits", "decimals", "scale", "reference", "note", "file"},
        file, p);
    TableSpec s;
    s.title = get_string(t, "title", file, p, true);
    check_braces(plan, s.title, file, p + "/title");  // filled per split; checked now
    s.id = get_string(t, "id", file, p, false, slug(s.title));
    if (!t.contains("rows"))
        fail(file, p + "/rows", "missing; expected an axis name or list of them");
    s.rows = get_axes(plan, t, "rows", file, p);
    if (s.rows.empty()) fail(file, p + "/rows", "expected at least one axis");
    s.cols = get_axes(plan, t, "cols", file, p);
    s.blocks = get_axes(plan, t, "blocks", file, p);
    s.block_title = get_string(t, "block_title", file, p, false);
    if (s.block_title.empty())
        for (const auto& b : s.blocks)
            s.block_title += (s.block_title.empty() ? "" : ", ") + b + " {" + b + "}";
    for (size_t open = s.block_title.find('{'); open != std::string::npos;
         open = s.block_title.find('{', open + 1)) {  // only the block axes fill a block's title
        const size_t close = s.block_title.find('}', open);
        if (close == std::string::npos) fail(file, p + "/block_title", "unclosed '{'");
        const std::string axis = s.block_title.substr(open + 1, close - open - 1);
        if (std::find(s.blocks.begin(), s.blocks.end(), axis) == s.blocks.end())
            fail(file, p + "/block_title",
                 "'{" + axis + "}' is not one of the table's \"blocks\" axes (" + list(s.blocks) +
                     ")");
    }
    if (t.contains("value") == t.contains("values"))
        fail(file, p + "/value",
             "expected exactly one of \"value\" (one value) or \"values\" (a list)");
    if (t.contains("value")) {
        if (t.contains("cell") && t.contains("aggregate"))
            fail(file, p + "/aggregate",
                 "goes with \"value\" alone; \"cell\" names the statistics");
        s.legacy = !t.contains("cell");
        ojson one = t;
        if (!t.contains("cell")) {
            const std::string a = get_aggregate(t, file, p);
            if (a == "pooled") {
                const MetricOutput* out =
                    Registry::get().output_for(get_string(t, "value", file, p, true));
                if (!out || !out->pool)
                    fail(file, p + "/aggregate",
                         "'" + t["value"].get<std::string>() +
                             "' has no pooled form; use mean, median, ...");
            }
            one["cell"] = "{" + std::string(a == "count" ? "n" : a) + "}";
        } else if (t.contains("aggregate")) {
            get_aggregate(t, file, p);
        }
        s.values.push_back(read_value(plan, t["value"], one, file, p + "/value", p));
    } else {
        if (t.contains("aggregate"))
            fail(file, p + "/aggregate", "goes with \"value\"; with \"values\" use \"cell\"");
        const ojson& vs = t["values"];
        if (!vs.is_array() || vs.empty())
            fail(file, p + "/values", "expected a non-empty list of values");
        for (size_t i = 0; i < vs.size(); ++i)
            s.values.push_back(
                read_value(plan, vs[i], t, file, p + "/values/" + std::to_string(i), p));
        std::set<std::string> labels;
        for (size_t i = 0; i < s.values.size(); ++i)
            if (!labels.insert(s.values[i].label).second)
                fail(file, p + "/values/" + std::to_string(i),
                     "a second value labelled '" + s.values[i].label +
                         "'; give it its own \"label\"");
    }
    s.where = read_where(plan, t, file, p);
    if (t.contains("split")) {
        s.split = get_string(t, "split", file, p, true);
        check_axis(plan, *s.split, file, p + "/split");
    }
    s.note = get_string(t, "note", file, p, false);
    s.file = get_string(t, "file", file, p, false);
    if (t.contains("file") && (s.file.empty() || slug(s.file) != s.file))
        fail(file, p + "/file", "expected a file stem of lowercase letters, digits and '_'");
    if (t.contains("reference")) {
        const ojson& r = t["reference"];
        const std::string rp = p + "/reference";
        check_keys(r, {"source", "cells"}, file, rp);
        s.reference_source = get_string(r, "source", file, rp, true);
        if (!r.contains("cells") || !r["cells"].is_array())
            fail(file, rp + "/cells",
                 "expected a list of {\"row\", \"col\", \"ref\"} (or \"cols\": {col: ref})");
        for (size_t i = 0; i < r["cells"].size(); ++i) {
            const ojson& c = r["cells"][i];
            const std::string cp = rp + "/cells/" + std::to_string(i);
            check_keys(c, {"split", "block", "row", "col", "value", "ref", "cols"}, file, cp);
            ReferenceCell rc;
            rc.split = get_string(c, "split", file, cp, false);
            rc.block = get_string(c, "block", file, cp, false);
            rc.row = get_string(c, "row", file, cp, true);
            rc.value = get_string(c, "value", file, cp, false);
            if (c.contains("cols") == (c.contains("ref") || c.contains("col")))
                fail(file, cp, "expected \"col\" with \"ref\", or \"cols\": {col: ref}");
            if (c.contains("cols")) {
                if (!c["cols"].is_object() || c["cols"].empty())
                    fail(file, cp + "/cols", "expected an object {col: number}");
                for (const auto& [col, ref] : c["cols"].items()) {
                    ReferenceCell one = rc;
                    one.col = col;
                    one.pointer = cp + "/cols/" + pointer_token(col);
                    if (!ref.is_number()) fail(file, one.pointer, "expected a number");
                    one.number = ref.get<double>();
                    s.references.push_back(one);
                }
            } else {
                rc.col = get_string(c, "col", file, cp, false);
                if (!c.contains("ref") || !c["ref"].is_number())
                    fail(file, cp + "/ref", "expected a number");
                rc.number = c["ref"].get<double>();
                rc.pointer = cp;
                s.references.push_back(rc);
            }
        }
    }
    return s;
}

std::vector<std::string> get_axis_list(const Plan& plan, const ojson& t, const std::string& key,
                                       const std::string& file, const std::string& p) {
    return get_axes(plan, t, key, file, p);
}

PlotSpec read_plot(const Plan& plan, const ojson& t, const std::string& file,
                   const std::string& p) {
    check_keys(t,
               {"type", "title", "x", "y", "series", "split", "logx", "logy", "aggregate", "error",
                "scale", "where", "xlabel", "ylabel", "file"},
               file, p);
    PlotSpec s;
    s.type = get_string(t, "type", file, p, false, "line");
    if (s.type != "line" && s.type != "bar")
        fail(file, p + "/type", "expected \"line\" or \"bar\"");
    s.x = get_string(t, "x", file, p, true);
    check_axis(plan, s.x, file, p + "/x");
    s.y = get_string(t, "y", file, p, true);
    check_value_name(plan, s.y, file, p + "/y");
    s.series = get_axis_list(plan, t, "series", file, p);
    if (t.contains("split")) {
        s.split = get_string(t, "split", file, p, true);
        check_axis(plan, *s.split, file, p + "/split");
    }
    s.title = get_string(t, "title", file, p, false, s.y + " vs " + s.x);
    s.logx = get_bool(t, "logx", file, p);
    s.logy = get_bool(t, "logy", file, p);
    s.aggregate = get_aggregate(t, file, p);
    if (s.aggregate == "pooled")
        fail(file, p + "/aggregate", "plots take mean, median, min, max, std or count");
    s.error = get_string(t, "error", file, p, false, "none");
    if (s.error != "none" && s.error != "std")
        fail(file, p + "/error", "expected \"none\" or \"std\" (error bars of the sample std)");
    s.scale = get_number(t, "scale", file, p, 1.0);
    s.where = read_where(plan, t, file, p);
    s.xlabel = get_string(t, "xlabel", file, p, false, s.x);
    s.ylabel = get_string(t, "ylabel", file, p, false,
                          s.aggregate == "mean" ? s.y : s.y + " (" + s.aggregate + ")");
    s.file = get_string(t, "file", file, p, false, slug(s.title));
    if (s.file.empty() || s.file.find('/') != std::string::npos || s.file[0] == '.')
        fail(file, p + "/file", "expected a plain file name without folders");
    return s;
}

CellSelector read_selector(const ojson& t, const std::string& key, const std::string& file,
                           const std::string& p) {
    CellSelector c;
    if (!t.contains(key)) return c;
    const ojson& v = t[key];
    const std::string q = p + "/" + key;
    check_keys(v, {"split", "block", "row", "col", "value"}, file, q);
    c.split = get_string(v, "split", file, q, false);
    c.block = get_string(v, "block", file, q, false);
    c.row = get_string(v, "row", file, q, false);
    c.col = get_string(v, "col", file, q, false);
    c.value = get_string(v, "value", file, q, false);
    return c;
}

ClaimSpec read_claim(const Plan& plan, const ojson& t, const std::string& file,
                     const std::string& p) {
    check_keys(t,
               {"id", "claim", "source", "table", "check", "a", "b", "than", "factor", "among",
                "at_least", "tolerance", "relative"},
               file, p);
    ClaimSpec c;
    c.pointer = p;
    c.text = get_string(t, "claim", file, p, true);
    c.id = get_string(t, "id", file, p, false, slug(c.text));
    c.source = get_string(t, "source", file, p, false);
    c.table = get_string(t, "table", file, p, true);
    const auto it = std::find_if(plan.tables.begin(), plan.tables.end(),
                                 [&](const TableSpec& s) { return s.id == c.table; });
    if (it == plan.tables.end()) {
        std::vector<std::string> ids;
        for (const auto& s : plan.tables) ids.push_back(s.id);
        fail(file, p + "/table", "no table with id '" + c.table + "'; tables: " + list(ids));
    }
    c.check = get_string(t, "check", file, p, true);
    static const std::vector<std::string> checks = {"below", "above", "lowest", "highest",
                                                    "within"};
    if (std::find(checks.begin(), checks.end(), c.check) == checks.end())
        fail(file, p + "/check", "expected one of " + list(checks) + ", got \"" + c.check + "\"");
    if (!t.contains("a")) fail(file, p + "/a", "missing; expected the cells {\"row\": ..., ...}");
    c.a = read_selector(t, "a", file, p);
    c.b = read_selector(t, "b", file, p);
    if (t.contains("than")) c.than = get_number(t, "than", file, p, 0);
    const bool pairwise = c.check == "below" || c.check == "above";
    if (pairwise && t.contains("b") == t.contains("than"))
        fail(file, p + "/b",
             "\"" + c.check + "\" takes \"b\" (other cells) or \"than\" (a number)");
    if (!pairwise && (t.contains("b") || t.contains("than")))
        fail(file, p + (t.contains("b") ? "/b" : "/than"), "only \"below\" and \"above\" take it");
    if (pairwise && t.contains("b") && c.b.any())
        fail(file, p + "/b", "names no cell key; e.g. {\"row\": \"Raw\"}");
    if (t.contains("factor")) {
        if (!pairwise || !t.contains("b"))
            fail(file, p + "/factor", "only \"below\" and \"above\" with \"b\" take it");
        c.factor = get_number(t, "factor", file, p, 1);
        if (!(c.factor > 0)) fail(file, p + "/factor", "expected a number > 0");
    }
    c.among = get_string(t, "among", file, p, false, "row");
    if (c.among != "row" && c.among != "col" && c.among != "block" && c.among != "value")
        fail(file, p + "/among", "expected \"row\", \"col\", \"block\" or \"value\"");
    if (t.contains("among") && c.check != "lowest" && c.check != "highest")
        fail(file, p + "/among", "only \"lowest\" and \"highest\" take it");
    if (t.contains("at_least"))
        c.at_least = static_cast<size_t>(get_int(t, "at_least", file, p, 1, 1 << 30, 1));
    if (c.check == "within") {
        if (!t.contains("tolerance")) fail(file, p + "/tolerance", "missing; \"within\" needs it");
        c.tolerance = get_number(t, "tolerance", file, p, 0);
        if (c.tolerance < 0) fail(file, p + "/tolerance", "expected a number >= 0");
        c.relative = get_bool(t, "relative", file, p);
    } else if (t.contains("tolerance") || t.contains("relative")) {
        fail(file, p + (t.contains("tolerance") ? "/tolerance" : "/relative"),
             "only \"within\" takes it");
    }
    return c;
}

}  // namespace

bool plan_reports(const Plan& plan, const std::string& value_name) {
    const MetricOutput* out = Registry::get().output_for(value_name);
    if (out && out->per_stage && value_name.size() > out->name.size() &&
        value_name[out->name.size()] == '.') {
        const std::string stage = value_name.substr(out->name.size() + 1);
        if (std::find(plan.stage_names.begin(), plan.stage_names.end(), stage) ==
            plan.stage_names.end())
            return false;
    }
    // "fscore@0.05" needs a plan metric reporting that output whose parameters give "@0.05".
    const size_t at = value_name.find('@');
    const std::string suffix = at == std::string::npos ? "" : value_name.substr(at + 1);
    for (const auto& m : plan.metrics)
        for (const auto& o : m.info->outputs) {
            if (&o != out) continue;
            if (suffix.empty()) return true;
            for (const auto& [k, v] : m.params.values().items())
                if ((v.is_string() ? v.get<std::string>() : v.dump()) == suffix) return true;
        }
    return false;
}

std::string slug(const std::string& title) {
    std::string s;
    for (char c : title) {
        if (std::isalnum(static_cast<unsigned char>(c)))
            s += static_cast<char>(std::tolower(c));
        else if (!s.empty() && s.back() != '_')
            s += '_';
    }
    while (!s.empty() && s.back() == '_') s.pop_back();
    return s.empty() ? "table" : s;
}

void read_report_specs(const ojson& m, const std::string& file, Plan& plan) {
    for (const char* key : {"tables", "plots", "claims"}) {
        if (!m.contains(key)) continue;
        if (!m[key].is_array()) fail(file, std::string("/") + key, "expected a list");
        for (size_t i = 0; i < m[key].size(); ++i) {
            const std::string p = std::string("/") + key + "/" + std::to_string(i);
            if (std::string(key) == "tables") {
                TableSpec t = read_table(plan, m[key][i], file, p);
                auto taken = [&](const std::string& id) {
                    return std::any_of(plan.tables.begin(), plan.tables.end(),
                                       [&](const TableSpec& o) { return o.id == id; });
                };
                if (taken(t.id) && m[key][i].contains("id"))
                    fail(file, p + "/id",
                         "a second table with id '" + t.id + "'; give one an id of its own");
                const std::string base = t.id;  // a title's slug: made unique, as file stems are
                for (int n = 2; taken(t.id); ++n) t.id = base + "_" + std::to_string(n);
                plan.tables.push_back(std::move(t));
            } else if (std::string(key) == "plots") {
                PlotSpec plot = read_plot(plan, m[key][i], file, p);
                for (const auto& other : plan.plots)
                    if (other.file == plot.file)
                        fail(file, p + (m[key][i].contains("file") ? "/file" : "/title"),
                             "a second plot with file '" + plot.file +
                                 "'; give one a \"file\" of its own");
                plan.plots.push_back(std::move(plot));
            } else {
                plan.claims.push_back(read_claim(plan, m[key][i], file, p));
            }
        }
    }
}

}  // namespace pcb::detail
