// CI gate: compare the stored metrics of a results folder against a baseline file.
//
// Baseline (JSON, written by `pcbench compare DIR --write-baseline FILE`):
//   {"schema": "pcbench-baseline/1", "experiment": name,
//    "policy": {"abs_tol": 1e-9, "rel_tol": 1e-6, "ignore": ["time_s", "time_s.*"],
//               "metrics": {"<value>": {"abs_tol": .., "rel_tol": ..}}},
//    "runs": {"<run_id>": {"label": "...", "metrics": {"<value>": number}}}}
// A value regresses when it is worse than the baseline by more than max(abs_tol, rel_tol*|base|)
// in its registered direction (lower/higher is better); a value without a direction regresses on
// any change past the tolerance. A baseline run or value missing from the results is a
// regression; results the baseline does not know are listed, not failed.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "harness/manifest.hpp"
#include "harness/record.hpp"

namespace pcb {

inline constexpr const char* kBaselineSchema = "pcbench-baseline/1";

/// Baseline of the ok records, with the default policy (timing values ignored), or with `policy`
/// when given (rewriting a baseline keeps its hand-set tolerances, ignores and note).
ojson make_baseline(const Plan& plan, const std::vector<RunRecord>& records,
                    const ojson* policy = nullptr);

struct CompareResult {
    size_t checked = 0, regressions = 0, improvements = 0, missing = 0, new_runs = 0;
    std::string markdown;
};

CompareResult compare_to_baseline(const std::vector<RunRecord>& records, const ojson& baseline,
                                  const std::string& baseline_file);
/// The same, reading the baseline from `baseline_file` (invalid JSON: an error naming it).
CompareResult compare_to_baseline_file(const std::vector<RunRecord>& records,
                                       const std::string& baseline_file);

}  // namespace pcb
