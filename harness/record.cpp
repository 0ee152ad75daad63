#include "harness/record.hpp"

#include <cmath>

#include "core/error.hpp"

namespace pcb {

void NamedValues::set(const std::string& name, double v) {
    auto [it, fresh] = index_.emplace(name, items_.size());
    if (fresh)
        items_.emplace_back(name, v);
    else
        items_[it->second].second = v;
}

void NamedValues::add(const std::string& name, double v) { set(name, get(name).value_or(0) + v); }

std::optional<double> NamedValues::get(const std::string& name) const {
    auto it = index_.find(name);
    if (it == index_.end()) return std::nullopt;
    return items_[it->second].second;
}

double NamedValues::at(const std::string& name) const {
    const auto v = get(name);
    if (!v) throw Error("no value named '" + name + "'");
    return *v;
}

void NamedValues::erase_if_name(const std::function<bool(const std::string&)>& pred) {
    std::vector<std::pair<std::string, double>> kept;
    for (auto& item : items_)
        if (!pred(item.first)) kept.push_back(std::move(item));
    items_.clear();
    index_.clear();
    for (auto& [k, v] : kept) set(k, v);
}

ojson count_json(double v) {
    if (std::isfinite(v) && v == std::floor(v) && std::fabs(v) < 9.007199254740992e15)
        return static_cast<int64_t>(v);
    return v;
}

std::string format_count(double v) { return count_json(v).dump(); }

namespace {

ojson values_json(const NamedValues& values, bool counts) {
    ojson j = ojson::object();
    for (const auto& [k, v] : values) j[k] = counts ? count_json(v) : ojson(v);
    return j;
}

NamedValues values_from(const ojson& j, const char* key, const std::string& where) {
    if (!j.contains(key) || !j[key].is_object())
        throw Error(where + ": no object \"" + std::string(key) + "\"");
    NamedValues out;
    for (const auto& [k, v] : j[key].items()) {
        if (v.is_number())
            out.set(k, v.get<double>());
        else if (v.is_null())  // NaN and infinities are written as null by JSON
            out.set(k, std::nan(""));
        else
            throw Error(where + ": /" + key + "/" + k + ": expected a number, got " + v.dump());
    }
    return out;
}

}  // namespace

ojson to_json(const RunRecord& r) {
    ojson j;
    j["schema"] = kRecordSchema;
    j["run_id"] = r.run_id;
    j["experiment"] = r.experiment;
    j["index"] = r.index;
    j["status"] = r.status;
    j["error"] = r.error ? ojson(*r.error) : ojson(nullptr);
    j["axes"] = r.axes;
    j["metrics"] = values_json(r.metrics, false);
    j["timings_s"] = values_json(r.timings_s, false);
    j["counts"] = values_json(r.counts, true);
    j["seed"] = r.seed;
    j["data_seed"] = r.data_seed;
    if (r.data_seed_b) j["data_seed_b"] = *r.data_seed_b;
    j["metric_entries"] = r.metric_entries;
    j["pool_stats"] = ojson::object();
    for (const auto& [value, stats] : r.pool_stats)
        for (const auto& [k, v] : stats) j["pool_stats"][value][k] = v;
    if (!r.process.is_null()) j["process"] = r.process;
    if (!r.worker.is_null()) j["worker"] = r.worker;
    if (!r.outputs.is_null()) j["outputs"] = r.outputs;
    if (!r.rescored.is_null()) j["rescored"] = r.rescored;
    j["provenance"] = r.provenance;
    return j;
}

RunRecord record_from_json(const ojson& j, const std::string& where) {
    if (!j.is_object() || j.value("schema", ojson()) != kRecordSchema)
        throw Error(where + ": not a record of schema " + kRecordSchema);
    RunRecord r;
    for (const char* key : {"run_id", "status"})
        if (!j.contains(key) || !j[key].is_string())
            throw Error(where + ": no string \"" + std::string(key) + "\"");
    r.run_id = j["run_id"].get<std::string>();
    r.status = j["status"].get<std::string>();
    r.experiment = j.value("experiment", "");
    if (!j.contains("index") || !j["index"].is_number_unsigned()) throw Error(where + ": no index");
    r.index = j["index"].get<size_t>();
    if (!j.contains("error") || !(j["error"].is_null() || j["error"].is_string()))
        throw Error(where + ": no error field");
    if (j["error"].is_string()) r.error = j["error"].get<std::string>();
    if (!j.contains("axes") || !j["axes"].is_object()) throw Error(where + ": no object \"axes\"");
    r.axes = j["axes"];
    r.metrics = values_from(j, "metrics", where);
    r.timings_s = values_from(j, "timings_s", where);
    r.counts = values_from(j, "counts", where);
    try {
        r.seed = j.value("seed", uint64_t{0});
        r.data_seed = j.value("data_seed", uint64_t{0});
        if (j.contains("data_seed_b")) r.data_seed_b = j["data_seed_b"].get<uint64_t>();
        if (j.contains("metric_entries"))
            r.metric_entries = j["metric_entries"].get<std::vector<std::string>>();
        if (j.contains("pool_stats"))
            for (const auto& [value, stats] : j["pool_stats"].items())
                for (const auto& [k, v] : stats.items()) r.pool_stats[value][k] = v.get<double>();
    } catch (const ojson::exception& e) {
        throw Error(where + ": " + e.what());
    }
    r.provenance = j.value("provenance", ojson());
    r.process = j.value("process", ojson());
    r.worker = j.value("worker", ojson());
    r.outputs = j.value("outputs", ojson());
    r.rescored = j.value("rescored", ojson());
    return r;
}

ojson process_info(const std::string& command, int exit_status, int signal, bool timed_out,
                   const std::string& stdout_tail, const std::string& stderr_tail) {
    return {{"command", command},     {"exit_status", exit_status}, {"signal", signal},
            {"timed_out", timed_out}, {"stdout", stdout_tail},      {"stderr", stderr_tail}};
}

ojson worker_info(const std::string& description, std::optional<int> signal,
                  std::optional<int> exit_status) {
    ojson w = {{"description", description}};
    if (signal) w["signal"] = *signal;
    if (exit_status) w["exit_status"] = *exit_status;
    return w;
}

void set_peak_resident_mb(RunRecord& r, double mb) {
    if (!r.worker.is_object()) r.worker = ojson::object();
    r.worker["peak_resident_mb"] = mb;
}

ojson rescore_note(const std::string& at, const std::vector<std::string>& metrics,
                   bool from_outputs, const std::string& why) {
    ojson note = {{"at", at},
                  {"metrics", metrics},
                  {"from", from_outputs ? "kept outputs" : "stages run again"}};
    if (!from_outputs) note["why"] = why;
    return note;
}

}  // namespace pcb
