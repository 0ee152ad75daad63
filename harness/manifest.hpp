// Manifest: parse and validate a manifest, and expand it into a plan of runs (harness/plan.hpp;
// docs/design.md "Manifest", "Runs"). Names and seeds come from harness/identity.hpp.
//
// Top-level keys: name (required), seed, description, dataset | datasets, stages, sweep,
// metrics, tables, plots, limits (plan.hpp RunLimits). A method entry is {"method", "label",
// "params", "grid", "zip", "limits"}; a dataset entry is the same with "generator" instead of
// "method", plus optional "pairs": {"gap": G} pairs view i with view i+G; {"max_distance_m": D,
// "min_distance_m": d} pairs every i < j whose positions are d <= |t_i - t_j| < D apart; "limit": N
// keeps N of them, evenly spread. Pairs need a sequence generator (DatasetInfo::poses). `grid` is a
// cartesian product, `zip` varies its lists together, `sweep` ({"stage.param": [..]}, also
// "dataset.param") crosses every entry of the named stage. Labels may name parameters in braces
// ("GNG {neurons}n"). Every error is a pcb::ManifestError "<file>: <JSON pointer>: <what was
// expected>".
#pragma once

#include <optional>
#include <string>

#include "harness/plan.hpp"

namespace pcb {

/// Reads, validates and expands a manifest file. `origin` defaults to the manifest's folder and
/// the current working directory.
Plan load_plan(const std::string& path, const std::optional<PlanOrigin>& origin = std::nullopt);
/// Same for an already parsed manifest (`file` names it in errors; relative paths resolve as
/// if it were a file there).
Plan make_plan(const ojson& manifest, const std::string& file,
               const std::optional<PlanOrigin>& origin = std::nullopt);
/// The default origin of a manifest file: its folder and the working directory.
PlanOrigin origin_of(const std::string& manifest_file);

}  // namespace pcb
