#include "harness/compare.hpp"

#include <cmath>
#include <set>
#include <sstream>

#include "core/error.hpp"
#include "core/fs.hpp"
#include "core/registry.hpp"
#include "harness/collect.hpp"
#include "harness/labels.hpp"

namespace pcb {

namespace {

bool ignored(const ojson& policy, const std::string& name) {
    for (const auto& pat : policy.value("ignore", ojson::array())) {
        const std::string p = pat.get<std::string>();
        if (p == name) return true;
        if (!p.empty() && p.back() == '*' && name.compare(0, p.size() - 1, p, 0, p.size() - 1) == 0)
            return true;
    }
    return false;
}

struct Tolerance {
    double abs_tol, rel_tol;
};

Tolerance tolerance_for(const ojson& policy, const std::string& name) {
    Tolerance t{policy.value("abs_tol", 1e-9), policy.value("rel_tol", 1e-6)};
    if (policy.contains("metrics") && policy["metrics"].contains(name)) {
        const auto& m = policy["metrics"][name];
        t.abs_tol = m.value("abs_tol", t.abs_tol);
        t.rel_tol = m.value("rel_tol", t.rel_tol);
    }
    return t;
}

}  // namespace

ojson make_baseline(const Plan& plan, const std::vector<RunRecord>& records, const ojson* policy) {
    ojson b;
    b["schema"] = kBaselineSchema;
    b["experiment"] = plan.name;
    ojson ignore = ojson::array();
    std::set<std::string> seen;
    for (const auto& [name, info] : Registry::get().metrics())
        for (const auto& out : info.outputs)
            if (out.timing && seen.insert(out.name).second) {
                ignore.push_back(out.name);
                ignore.push_back(out.name + ".*");
            }
    b["policy"] = {
        {"abs_tol", 1e-9}, {"rel_tol", 1e-6}, {"ignore", ignore}, {"metrics", ojson::object()}};
    if (policy) b["policy"] = *policy;
    b["runs"] = ojson::object();
    for (const auto& r : records) {
        if (!r.ok()) continue;
        ojson metrics = ojson::object();
        for (const auto& [k, v] : r.metrics)
            if (!ignored(b["policy"], k)) metrics[k] = v;
        b["runs"][r.run_id] = {{"label", run_label(r.axes)}, {"metrics", metrics}};
    }
    return b;
}

namespace {
CompareResult compare_checked(const std::vector<RunRecord>& records, const ojson& baseline,
                              const std::string& baseline_file);
}  // namespace

CompareResult compare_to_baseline(const std::vector<RunRecord>& records, const ojson& baseline,
                                  const std::string& baseline_file) {
    try {
        return compare_checked(records, baseline, baseline_file);
    } catch (const ojson::exception& e) {  // a field of the wrong type in a hand-edited baseline
        throw Error(baseline_file + ": malformed baseline: " + e.what());
    }
}

namespace {
CompareResult compare_checked(const std::vector<RunRecord>& records, const ojson& baseline,
                              const std::string& baseline_file) {
    const bool is_baseline = baseline.is_object() && baseline.contains("schema") &&
                             baseline["schema"].is_string() &&
                             baseline["schema"].get<std::string>() == kBaselineSchema &&
                             baseline.contains("runs") && baseline["runs"].is_object();
    if (!is_baseline)
        throw Error(baseline_file + ": not a pcbench baseline (expected \"schema\": \"" +
                    kBaselineSchema + "\" and a \"runs\" object)");
    const ojson policy = baseline.value("policy", ojson::object());
    std::map<std::string, const RunRecord*> by_id;
    for (const auto& r : records) by_id[r.run_id] = &r;
    CompareResult res;
    std::ostringstream rows, improved;
    for (const auto& [id, base] : baseline["runs"].items()) {
        const std::string label = base.value("label", "");
        auto it = by_id.find(id);
        if (it == by_id.end() || !it->second->ok()) {
            ++res.regressions, ++res.missing;
            const std::string why = it == by_id.end() ? "run missing" : "run " + it->second->status;
            rows << "| " << id << " | " << label << " | (all) | — | — | " << why << " |\n";
            continue;
        }
        const NamedValues& cur = it->second->metrics;
        const ojson base_metrics = base.value("metrics", ojson::object());
        for (const auto& [name, bv] : base_metrics.items()) {
            if (ignored(policy, name) || !bv.is_number()) continue;
            ++res.checked;
            const double b = bv.get<double>();
            const std::optional<double> value = cur.get(name);
            if (!value || std::isnan(*value)) {  // NaN: null in the record, as no value
                ++res.regressions, ++res.missing;
                rows << "| " << id << " | " << label << " | " << name << " | " << format_number(b)
                     << " | — | value missing |\n";
                continue;
            }
            const double c = *value;
            const Tolerance t = tolerance_for(policy, name);
            const double tol = std::max(t.abs_tol, t.rel_tol * std::fabs(b));
            const MetricOutput* out = Registry::get().output_for(name);
            const Direction dir = out ? out->direction : Direction::none;
            const double worse = dir == Direction::higher  ? b - c
                                 : dir == Direction::lower ? c - b
                                                           : std::fabs(c - b);
            if (!std::isfinite(c) || worse > tol) {
                ++res.regressions;
                rows << "| " << id << " | " << label << " | " << name << " | " << format_number(b)
                     << " | " << format_number(c) << " | worse by "
                     << format_number(std::fabs(c - b)) << " (tolerance " << format_number(tol)
                     << ", " << to_string(dir) << " is better) |\n";
            } else if (-worse > tol && dir != Direction::none) {
                ++res.improvements;
                improved << "- " << id << " " << label << ": " << name << " " << format_number(b)
                         << " → " << format_number(c) << "\n";
            }
        }
    }
    for (const auto& [id, r] : by_id)
        if (!baseline["runs"].contains(id)) ++res.new_runs;
    std::ostringstream md;
    md << "## pcbench compare against " << baseline_file << "\n\n"
       << (res.regressions ? "**REGRESSION**" : "**OK**") << ": " << res.checked
       << " values checked, " << res.regressions << " regressions (" << res.missing << " missing), "
       << res.improvements << " improvements, " << res.new_runs << " runs not in the baseline\n";
    if (res.regressions)
        md << "\n| run | label | value | baseline | current | why |\n|---|---|---|---:|---:|---|\n"
           << rows.str();
    if (res.improvements)
        md << "\nImprovements past tolerance (update the baseline to keep them):\n"
           << improved.str();
    res.markdown = md.str();
    return res;
}

}  // namespace

CompareResult compare_to_baseline_file(const std::vector<RunRecord>& records,
                                       const std::string& baseline_file) {
    ojson b;
    try {
        b = ojson::parse(read_file(baseline_file));
    } catch (const ojson::parse_error& e) {
        throw Error(baseline_file + ": invalid JSON (" + e.what() + ")");
    }
    return compare_to_baseline(records, b, baseline_file);
}

}  // namespace pcb
