// The plan of an experiment: its runs, each a dataset item and one method configuration per
// stage, with the metrics and report specs they share (docs/design.md "Manifest", "Runs").
// harness/manifest.hpp makes a Plan from a manifest; harness/identity.hpp names and seeds it.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "core/params.hpp"
#include "core/registry.hpp"

namespace pcb {

using ojson = nlohmann::ordered_json;

struct TableSpec {
    std::string title;  // may name axes in braces: "{detector.radius_m}"
    std::vector<std::string> rows, cols;
    std::string value;               // a reported metric value name
    std::string aggregate = "mean";  // mean, median, min, max, std (sample), count
    std::optional<std::string> split;
    int digits = 4;  // significant digits in the Markdown and LaTeX forms
};

struct PlotSpec {
    std::string type = "line";  // line | bar
    std::string title, x, y;
    std::optional<std::string> series;
    bool logx = false, logy = false;
    std::string aggregate = "mean";
    std::string file;  // PNG name without extension
};

struct MetricSpec {
    std::string name;
    const MetricInfo* info = nullptr;
    Params params;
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
    std::vector<Run> runs;
};

}  // namespace pcb
