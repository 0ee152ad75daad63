// Result store: DIR/manifest.json (the manifest the runs came from) with DIR/origin.json (where
// its relative paths resolved: harness/plan.hpp PlanOrigin), DIR/runs/<run_id>.json (one
// record per run, written atomically), DIR/runs.csv (collect). The store is also the queue of a
// sharded sweep: every shard writes into the same layout.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "harness/manifest.hpp"
#include "harness/record.hpp"

namespace pcb {

std::string runs_dir(const std::string& out_dir);
std::string record_path(const std::string& out_dir, const std::string& run_id);

/// Writes the record atomically under runs/<run_id>.json.
void write_record(const std::string& out_dir, const RunRecord& record);
/// Reads one record file; throws pcb::Error naming the file when it is not a record.
RunRecord read_record(const std::string& path);

/// Every readable record under DIR/runs, by run id. Temporary files of writers are ignored (and,
/// with `clean_temp`, removed once older than 10 minutes: left by a killed writer, not another
/// process's write in flight); an unreadable record is reported on stderr and left out, so the
/// run counts as missing and is run again.
std::map<std::string, RunRecord> load_records(const std::string& out_dir, bool clean_temp = false);

/// The readable records of `run_ids` only (one file each, no listing of DIR/runs): what a shard
/// of a large sweep reads, instead of every record of the folder. Unreadable ones are reported
/// on stderr and left out, as by load_records.
std::map<std::string, RunRecord> load_records_of(const std::string& out_dir,
                                                 const std::vector<std::string>& run_ids);

/// Whether DIR/runs/<run_id>.json is a readable record with status ok.
bool stored_ok(const std::string& out_dir, const std::string& run_id);

/// Saves the manifest beside the runs (DIR/manifest.json), so report/compare need only DIR.
void save_manifest(const std::string& out_dir, const Plan& plan);

/// Plans DIR/manifest.json again (the runs that belong to the results), from DIR/origin.json's
/// folders when present.
Plan load_stored_plan(const std::string& out_dir);

}  // namespace pcb
