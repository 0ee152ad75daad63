#include "harness/collect.hpp"

#include <cmath>
#include <set>
#include <sstream>

#include "core/fs.hpp"

namespace pcb {

namespace {
template <class Map, class Take>
std::vector<RunRecord> in_plan_order(const Plan& plan, Map& stored, Take take) {
    std::vector<RunRecord> out;
    out.reserve(plan.runs.size());
    for (const auto& run : plan.runs) {
        auto it = stored.find(run.run_id);
        RunRecord r;
        if (it != stored.end()) {
            r = take(it->second);
        } else {
            r.run_id = run.run_id;
            r.status = status::missing;
        }
        // Labels and order are not part of the run id: take them from the current plan.
        r.axes = run.axes;
        r.index = run.index;
        out.push_back(std::move(r));
    }
    return out;
}
}  // namespace

std::vector<RunRecord> plan_records(const Plan& plan,
                                    const std::map<std::string, RunRecord>& stored) {
    return in_plan_order(plan, stored, [](const RunRecord& r) { return r; });
}

std::vector<RunRecord> plan_records(const Plan& plan, std::map<std::string, RunRecord>&& stored) {
    return in_plan_order(plan, stored, [](RunRecord& r) { return std::move(r); });
}

std::string csv_field(const std::string& s) {
    if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
    std::string out = "\"";
    for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
    return out + "\"";
}

std::string format_number(double v) { return ojson(v).dump(); }

namespace {

std::string cell(const ojson& v) {
    if (v.is_null()) return "";
    if (v.is_string()) return csv_field(v.get<std::string>());
    if (v.is_number_float()) return format_number(v.get<double>());
    return csv_field(v.dump());
}

std::vector<std::string> union_keys(const std::vector<RunRecord>& records,
                                    NamedValues RunRecord::*field) {
    std::vector<std::string> keys;
    std::set<std::string> seen;
    for (const auto& r : records)
        for (const auto& [k, v] : r.*field)
            if (seen.insert(k).second) keys.push_back(k);
    return keys;
}

}  // namespace

void write_runs_csv(const std::string& path, const Plan& plan,
                    const std::vector<RunRecord>& records) {
    const auto metric_keys = union_keys(records, &RunRecord::metrics);
    const auto timing_keys = union_keys(records, &RunRecord::timings_s);
    const auto count_keys = union_keys(records, &RunRecord::counts);
    std::ostringstream out;
    out << "run_id,status,index";
    for (const auto& a : plan.axis_names) out << "," << csv_field(a);
    for (const auto& k : metric_keys) out << "," << csv_field(k);
    for (const auto& k : timing_keys) out << "," << csv_field("timings_s." + k);
    for (const auto& k : count_keys) out << "," << csv_field("counts." + k);
    out << ",error\n";
    auto number = [](const std::optional<double>& v, bool count) {
        if (!v || std::isnan(*v)) return std::string();  // NaN: JSON null in the record
        return count ? format_count(*v) : format_number(*v);
    };
    for (const auto& r : records) {
        out << r.run_id << "," << r.status << "," << r.index;
        for (const auto& a : plan.axis_names)
            out << "," << (r.axes.contains(a) ? cell(r.axes[a]) : "");
        for (const auto& k : metric_keys) out << "," << number(r.metrics.get(k), false);
        for (const auto& k : timing_keys) out << "," << number(r.timings_s.get(k), false);
        for (const auto& k : count_keys) out << "," << number(r.counts.get(k), true);
        out << "," << (r.error ? csv_field(*r.error) : "") << "\n";
    }
    atomic_write_string(path, out.str());
}

}  // namespace pcb
