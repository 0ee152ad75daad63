#include "harness/specs.hpp"

#include <algorithm>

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

void check_value_name(const Plan& plan, const std::string& value, const std::string& file,
                      const std::string& p) {
    if (plan_reports(plan, value)) return;
    std::vector<std::string> names;
    for (const auto& m : plan.metrics)
        for (const auto& o : m.info->outputs) names.push_back(o.name);
    fail(file, p, "no metric of /metrics reports '" + value + "'; reported: " + list(names));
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

TableSpec read_table(const Plan& plan, const ojson& t, const std::string& file,
                     const std::string& p) {
    check_keys(t, {"title", "rows", "cols", "value", "aggregate", "split", "digits"}, file, p);
    TableSpec s;
    s.title = get_string(t, "title", file, p, true);
    // Braces name axes (filled per split); check them now, not after the sweep.
    for (size_t open = s.title.find('{'); open != std::string::npos;
         open = s.title.find('{', open + 1)) {
        const size_t close = s.title.find('}', open);
        if (close == std::string::npos) fail(file, p + "/title", "unclosed '{'");
        check_axis(plan, s.title.substr(open + 1, close - open - 1), file, p + "/title");
    }
    if (!t.contains("rows"))
        fail(file, p + "/rows", "missing; expected an axis name or list of them");
    s.rows = get_axes(plan, t, "rows", file, p);
    s.cols = get_axes(plan, t, "cols", file, p);
    s.value = get_string(t, "value", file, p, true);
    check_value_name(plan, s.value, file, p + "/value");
    s.aggregate = get_aggregate(t, file, p);
    if (s.aggregate == "pooled") {
        const MetricOutput* out = Registry::get().output_for(s.value);
        if (!out || !out->pool)
            fail(file, p + "/aggregate",
                 "'" + s.value + "' has no pooled form; use mean, median, ...");
    }
    if (t.contains("split")) {
        s.split = get_string(t, "split", file, p, true);
        check_axis(plan, *s.split, file, p + "/split");
    }
    if (t.contains("digits")) {
        if (!t["digits"].is_number_integer() || t["digits"].get<int>() < 1 ||
            t["digits"].get<int>() > 17)
            fail(file, p + "/digits", "expected an integer in [1, 17]");
        s.digits = t["digits"].get<int>();
    }
    return s;
}

PlotSpec read_plot(const Plan& plan, const ojson& t, const std::string& file,
                   const std::string& p) {
    check_keys(t, {"type", "title", "x", "y", "series", "logx", "logy", "aggregate", "file"}, file,
               p);
    PlotSpec s;
    s.type = get_string(t, "type", file, p, false, "line");
    if (s.type != "line" && s.type != "bar")
        fail(file, p + "/type", "expected \"line\" or \"bar\"");
    s.x = get_string(t, "x", file, p, true);
    check_axis(plan, s.x, file, p + "/x");
    s.y = get_string(t, "y", file, p, true);
    check_value_name(plan, s.y, file, p + "/y");
    if (t.contains("series")) {
        s.series = get_string(t, "series", file, p, true);
        check_axis(plan, *s.series, file, p + "/series");
    }
    s.title = get_string(t, "title", file, p, false, s.y + " vs " + s.x);
    s.logx = get_bool(t, "logx", file, p);
    s.logy = get_bool(t, "logy", file, p);
    s.aggregate = get_aggregate(t, file, p);
    if (s.aggregate == "pooled")
        fail(file, p + "/aggregate", "plots take mean, median, min, max, std or count");
    s.file = get_string(t, "file", file, p, false, slug(s.title));
    if (s.file.empty() || s.file.find('/') != std::string::npos || s.file[0] == '.')
        fail(file, p + "/file", "expected a plain file name without folders");
    return s;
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
    for (const char* key : {"tables", "plots"}) {
        if (!m.contains(key)) continue;
        if (!m[key].is_array()) fail(file, std::string("/") + key, "expected a list");
        for (size_t i = 0; i < m[key].size(); ++i) {
            const std::string p = std::string("/") + key + "/" + std::to_string(i);
            if (std::string(key) == "tables")
                plan.tables.push_back(read_table(plan, m[key][i], file, p));
            else
                plan.plots.push_back(read_plot(plan, m[key][i], file, p));
        }
    }
}

}  // namespace pcb::detail
