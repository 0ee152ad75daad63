#include "harness/collect.hpp"

#include <set>
#include <sstream>

#include "core/fs.hpp"

namespace pcb {

std::vector<ojson> plan_records(const Plan& plan, const std::map<std::string, ojson>& stored) {
    std::vector<ojson> out;
    for (const auto& run : plan.runs) {
        auto it = stored.find(run.run_id);
        if (it != stored.end()) {
            // Labels and order are not part of the run id: take them from the current plan.
            ojson r = it->second;
            r["axes"] = run.axes;
            r["index"] = run.index;
            out.push_back(std::move(r));
            continue;
        }
        ojson stub;
        stub["run_id"] = run.run_id;
        stub["index"] = run.index;
        stub["status"] = "missing";
        stub["error"] = nullptr;
        stub["axes"] = run.axes;
        stub["metrics"] = ojson::object();
        stub["timings_s"] = ojson::object();
        stub["counts"] = ojson::object();
        out.push_back(stub);
    }
    return out;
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

std::vector<std::string> union_keys(const std::vector<ojson>& records, const char* field) {
    std::vector<std::string> keys;
    std::set<std::string> seen;
    for (const auto& r : records)
        if (r.contains(field))
            for (const auto& [k, v] : r[field].items())
                if (seen.insert(k).second) keys.push_back(k);
    return keys;
}

}  // namespace

void write_runs_csv(const std::string& path, const Plan& plan, const std::vector<ojson>& records) {
    const auto metric_keys = union_keys(records, "metrics");
    const auto timing_keys = union_keys(records, "timings_s");
    const auto count_keys = union_keys(records, "counts");
    std::ostringstream out;
    out << "run_id,status,index";
    for (const auto& a : plan.axis_names) out << "," << csv_field(a);
    for (const auto& k : metric_keys) out << "," << csv_field(k);
    for (const auto& k : timing_keys) out << "," << csv_field("timings_s." + k);
    for (const auto& k : count_keys) out << "," << csv_field("counts." + k);
    out << ",error\n";
    for (const auto& r : records) {
        out << r["run_id"].get<std::string>() << "," << r["status"].get<std::string>() << ","
            << r["index"].dump();
        for (const auto& a : plan.axis_names)
            out << "," << (r["axes"].contains(a) ? cell(r["axes"][a]) : "");
        for (const auto& k : metric_keys)
            out << "," << (r["metrics"].contains(k) ? cell(r["metrics"][k]) : "");
        for (const auto& k : timing_keys)
            out << "," << (r["timings_s"].contains(k) ? cell(r["timings_s"][k]) : "");
        for (const auto& k : count_keys)
            out << "," << (r["counts"].contains(k) ? cell(r["counts"][k]) : "");
        out << "," << (r["error"].is_string() ? csv_field(r["error"].get<std::string>()) : "")
            << "\n";
    }
    atomic_write_string(path, out.str());
}

}  // namespace pcb
