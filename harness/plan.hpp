// The plan of an experiment: its runs, each a dataset item and one method configuration per
// stage, with the metrics and report specs they share (docs/design.md "Manifest", "Runs").
// harness/manifest.hpp makes a Plan from a manifest; harness/identity.hpp names and seeds it.
#pragma once

#include <algorithm>
#include <optional>
#include <string>
#include <vector>

#include "core/params.hpp"
#include "core/registry.hpp"

namespace pcb {

using ojson = nlohmann::ordered_json;

/// A record filter of a table, plot or value ("where": {"success": 1, "rte_m": {"<": 2}}):
/// `name` is an axis or a value name (a metric value, "counts.<name>", "timings_s.<name>"); a
/// run passes when every filter of its spec holds (docs/reports.md "Filters").
struct RecordFilter {
    std::string name, op;  // op: == != < <= > >= in
    ojson operand;         // a number, string or boolean; a list for "in"
    bool on_axis = false;  // `name` is an axis (else a value)
    std::string pointer;   // JSON pointer of the condition, for messages
};

/// One value of a table: a column group (several values side by side: RTE, RRE, Fail % ...).
struct ValueSpec {
    std::string value;  // a metric value name, "counts.<name>" or "timings_s.<name>"
    std::string label;  // its header (default: the value name)
    /// The cell: text with statistics in braces, "{mean} ± {std}", "{median}", "{n}"; the first
    /// statistic is the cell's number (references, differences and claims use it).
    std::string cell;
    std::vector<std::string> stats;   // the statistics `cell` names, in order
    std::vector<RecordFilter> where;  // besides the table's
    int digits = 4;                   // significant digits, unless decimals >= 0
    int decimals = -1;                // fixed decimals
    double scale = 1.0;               // every value times this (100 for a ratio as a percent)
};

/// A number of the paper beside one cell: the cell named by its rendered keys.
struct ReferenceCell {
    std::string split, block, row, col, value;  // "" = the table has one (or none)
    double number = 0;
    std::string pointer;
};

struct TableSpec {
    std::string id;     // claims name the table by it (default: slug of the title)
    std::string title;  // may name axes in braces: "{detector.radius_m}"
    std::vector<std::string> rows, cols, blocks;  // blocks: row blocks, one per value of them
    std::string block_title;                      // text of a block's header, axes in braces
    std::optional<std::string> split;             // one table per value
    std::vector<ValueSpec> values;                // at least one
    std::vector<RecordFilter> where;
    std::string reference_source;  // where the reference numbers come from ("papers/002 Table 1")
    std::vector<ReferenceCell> references;
    std::string note;     // text under the table
    std::string file;     // file stem (default: slug of the title); a split adds "_" + its slug
    bool legacy = false;  // written with "value"/"aggregate" (one value, the short footer)
};

struct PlotSpec {
    std::string type = "line";  // line | bar
    std::string title, x, y, xlabel, ylabel;
    std::vector<std::string> series;   // one curve (bar) per combination of their values
    std::optional<std::string> split;  // one panel per value
    bool logx = false, logy = false;
    std::string aggregate = "mean";
    std::string error = "none";  // none | std: error bars of the sample std
    double scale = 1.0;
    std::vector<RecordFilter> where;
    std::string file;  // image name without extension
};

/// A declarative check over the cells of a table (docs/reports.md "Claims").
struct CellSelector {
    std::string split, block, row, col, value;  // "" = any
    bool any() const {
        return split.empty() && block.empty() && row.empty() && col.empty() && value.empty();
    }
};

struct ClaimSpec {
    std::string id, text, source, table;
    std::string check;               // below | above | lowest | highest | within
    CellSelector a, b;               // b: below/above against other cells (its keys replace a's)
    std::optional<double> than;      // below/above against a number
    double factor = 1.0;             // below/above with b: against factor x the other cell
    std::string among = "row";       // lowest/highest: the dimension compared over
    std::optional<size_t> at_least;  // cells that must pass (default: all with data)
    double tolerance = 0;            // within
    bool relative = false;           // within: tolerance times |reference|
    std::string pointer;
};

struct MetricSpec {
    std::string name;
    const MetricInfo* info = nullptr;
    Params params;
    std::vector<std::string> only;  // "datasets": the dataset labels it scores (all when empty)
    std::string pointer;            // "/metrics/<i>"

    /// Whether the metric scores runs of the dataset labelled `label`.
    bool applies_to(const std::string& label) const {
        return only.empty() || std::find(only.begin(), only.end(), label) != only.end();
    }
};

/// Per-run limits of an isolated run (harness/worker.hpp): past `wall_s` seconds the worker is
/// killed and the run recorded `timeout`; past `memory_mb` MiB of resident memory (the worker
/// and every process it started) `out_of_memory`. 0 = no limit. From the manifest's top-level
/// "limits", replaced by an entry's own "limits" (dataset or method entry; when several entries
/// of a run set one, the largest applies). Not part of the run id: they do not change results.
struct RunLimits {
    double wall_s = 0, memory_mb = 0;
};

/// One method configuration of a stage, after grid/zip/sweep expansion.
struct StageConfig {
    std::string stage, method, label, pointer;
    const MethodInfo* info = nullptr;
    Params params;
    /// Files the configuration names (MethodInfo::named_files: an external command's script, a
    /// model), path as named -> SHA-256 of the content; part of the run id (identity.hpp).
    json files = json::object();
    std::optional<RunLimits> limits;  // the entry's "limits", when it has them
    ojson tags = ojson::object();     // the entry's "tags": axes of the reports, not of the run id
};

struct DatasetConfig {
    std::string generator, label, pointer;
    std::string item;    // the item id (for pairs of views: "A+B")
    std::string view_a;  // pairs of views only (manifest "pairs"): the two item ids; A = target
    std::string view_b;
    const DatasetInfo* info = nullptr;
    Params params;
    std::string key;           // identity.hpp dataset_key: names the item (or the pair of views)
    std::string key_a, key_b;  // pairs of views: the keys of the single views
    std::optional<RunLimits> limits;  // the entry's "limits", when it has them
    ojson tags = ojson::object();     // the entry's "tags"
    bool is_view_pair() const { return !view_b.empty(); }
};

struct Run {
    size_t index = 0;    // position in the plan
    std::string run_id;  // identity.hpp run_id
    DatasetConfig dataset;
    std::vector<StageConfig> stages;
    /// Seed of the dataset item (view A of a pair of views): derived from the manifest seed and
    /// the item's key, so every run on the same item sees the same data (identity.hpp).
    uint64_t data_seed = 0;
    uint64_t data_seed_b = 0;  // pairs of views: view B's, from B's key
    /// The run's own seed: derived from the manifest seed and the run id (identity.hpp run_seed).
    /// Metrics draw from it (MetricInput::seed; e.g. NUC's disk centres). Stages do not: their
    /// Context::seed comes from the view's data seed and the stages up to them (stage_seed).
    uint64_t seed = 0;
    ojson axes;  // "dataset", "dataset.<param>", "<stage>", "<stage>.<param>", ...
    RunLimits limits;
};

/// Where a manifest's relative paths resolve: an external command runs in `work_dir`, and
/// `files` lists may also be relative to `manifest_dir` (harness/content_files.hpp). Both
/// absolute; kept beside stored results (DIR/origin.json) so report/compare plan the same ids.
struct PlanOrigin {
    std::string manifest_dir, work_dir;
};

struct Plan {
    std::string name, file, description;
    PlanOrigin origin;
    uint64_t seed = 0;
    RunLimits limits;  // the manifest's top-level "limits" (each run's own are in Run::limits)
    ojson manifest;    // as read
    std::vector<std::string> stage_names;
    std::vector<std::string> axis_names;  // every axis key of the runs, in first-seen order
    std::vector<MetricSpec> metrics;
    std::vector<TableSpec> tables;
    std::vector<PlotSpec> plots;
    std::vector<ClaimSpec> claims;
    std::vector<Run> runs;
};

}  // namespace pcb
