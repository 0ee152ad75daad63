// The run record: what one run leaves (DIR/runs/<run_id>.json), the one definition of its keys.
// The runner, pipeline, store, collect, tables and compare read and write records only through
// RunRecord; its JSON form is written and read here and nowhere else (docs/design.md "Runs,
// records, store").
//
// JSON form (schema "pcbench-run/1"):
//   schema, run_id, experiment, index, status, error (string or null), axes {axis: value},
//   metrics {value name: real}, timings_s {stage | "dataset" | "metrics": seconds},
//   counts {"<name>[_b].<stage>" | points_in | ...: number}, seed, data_seed, [data_seed_b],
//   metric_entries [canonical metric entry], pool_stats {value: {stat: real}},
//   provenance {...}, and when they apply: process (an external command that failed), worker (a
//   worker process that died or was killed), outputs (--keep-outputs), rescored [...].
// Numbers: one format everywhere (record, runs.csv, tables): a count whose value is integral is
// an integer (11432, never 11432.0); metrics and timings are reals in their shortest round-trip
// form (0.5, 32768.0).
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "harness/plan.hpp"

namespace pcb {

inline constexpr const char* kRecordSchema = "pcbench-run/1";

/// Run statuses. Every status but ok is run again on resume; missing is a run with no record.
namespace status {
inline constexpr const char* ok = "ok";
inline constexpr const char* failed = "failed";                // a method or metric threw
inline constexpr const char* timeout = "timeout";              // a time limit passed
inline constexpr const char* crashed = "crashed";              // its worker process died
inline constexpr const char* out_of_memory = "out_of_memory";  // past limits.memory_mb
inline constexpr const char* missing = "missing";              // planned, no record (collect only)
}  // namespace status

/// Named numbers in the order they were first set (the order of runs.csv's columns).
class NamedValues {
public:
    void set(const std::string& name, double v);
    void add(const std::string& name, double v);  // set(name, get_or(name, 0) + v)
    bool contains(const std::string& name) const { return index_.count(name) > 0; }
    std::optional<double> get(const std::string& name) const;
    double at(const std::string& name) const;  // throws pcb::Error when absent
    bool empty() const { return items_.empty(); }
    size_t size() const { return items_.size(); }
    void erase_if_name(const std::function<bool(const std::string&)>& pred);
    auto begin() const { return items_.begin(); }
    auto end() const { return items_.end(); }
    bool operator==(const NamedValues& o) const { return items_ == o.items_; }

private:
    std::vector<std::pair<std::string, double>> items_;
    std::map<std::string, size_t> index_;
};

struct RunRecord {
    std::string run_id, experiment;
    size_t index = 0;
    std::string status = status::ok;
    std::optional<std::string> error;
    ojson axes = ojson::object();
    NamedValues metrics, timings_s, counts;
    uint64_t seed = 0, data_seed = 0;
    std::optional<uint64_t> data_seed_b;
    std::vector<std::string> metric_entries;  // identity.hpp metric_entry of each metric held
    std::map<std::string, std::map<std::string, double>> pool_stats;
    ojson provenance;  // null until set
    ojson process;     // external command that failed: {command, exit_status, signal, ...}
    ojson worker;      // worker process that died or was killed: {description, signal, ...}
    ojson outputs;     // --keep-outputs: harness/outputs.hpp
    ojson rescored;    // [{at, metrics, from, why}] when metrics were added later

    bool ok() const { return status == status::ok; }
    /// A failure: `status` with `error`.
    void fail(const std::string& st, const std::string& message) {
        status = st;
        error = message;
    }
};

/// The inner objects of a record, built here so that their keys are spelled once.
/// process: an external command that failed (core/process.hpp ProcessError's fields).
ojson process_info(const std::string& command, int exit_status, int signal, bool timed_out,
                   const std::string& stdout_tail, const std::string& stderr_tail);
/// worker: how the run's worker process ended ("signal 11 (SIGSEGV: ...)", the signal or the
/// exit status), and its peak resident memory when it was watched.
ojson worker_info(const std::string& description, std::optional<int> signal,
                  std::optional<int> exit_status);
void set_peak_resident_mb(RunRecord& r, double mb);
/// One entry of rescored: when, which metrics, from kept outputs or by running the stages again
/// (and why not from kept outputs).
ojson rescore_note(const std::string& at, const std::vector<std::string>& metrics,
                   bool from_outputs, const std::string& why);

/// The record's JSON form (above).
ojson to_json(const RunRecord& r);
/// Reads a record; throws pcb::Error "<where>: <what is wrong>" when it is not one.
RunRecord record_from_json(const ojson& j, const std::string& where);

/// The number format of records, runs.csv and tables: an integral count as an integer, any
/// other number in its shortest round-trip form.
ojson count_json(double v);
std::string format_count(double v);

}  // namespace pcb
