// Collect: the stored records of a plan, in plan order, and runs.csv (one row per planned run:
// run id, status, axes, metrics, timings, counts, error; pandas reads it as is).
#pragma once

#include <map>
#include <string>
#include <vector>

#include "harness/manifest.hpp"
#include "harness/record.hpp"

namespace pcb {

/// The record of every run of the plan, in plan order; a run with no record gets a stub with
/// status "missing" and its axes.
std::vector<RunRecord> plan_records(const Plan& plan,
                                    const std::map<std::string, RunRecord>& stored);
/// Same, moving the records out of `stored` (no copies: what `report` does with 10^5 records).
std::vector<RunRecord> plan_records(const Plan& plan, std::map<std::string, RunRecord>&& stored);

/// RFC 4180 CSV field.
std::string csv_field(const std::string& s);

/// Writes runs.csv atomically.
void write_runs_csv(const std::string& path, const Plan& plan,
                    const std::vector<RunRecord>& records);

/// Number formatting shared by CSV and tables: shortest round-trip for full precision (a real;
/// counts use record.hpp format_count).
std::string format_number(double v);

}  // namespace pcb
