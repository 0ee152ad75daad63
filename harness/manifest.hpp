// Manifest: parse, validate and expand into a plan of runs (docs/design.md "Manifest", "Runs").
//
// Top-level keys: name (required), seed, description, dataset | datasets, stages, sweep,
// metrics, tables, plots. A method entry is {"method", "label", "params", "grid", "zip"}; a
// dataset entry is the same with "generator" instead of "method", plus optional "pairs":
// {"gap": G} pairs view i with view i+G; {"max_distance_m": D, "min_distance_m": d} pairs every
// i < j whose positions are d <= |t_i - t_j| < D apart; "limit": N keeps N of them, evenly
// spread. Pairs need a sequence generator (DatasetInfo::poses). `grid` is a cartesian product,
// `zip` varies its lists together, `sweep` ({"stage.param": [..]}, also "dataset.param") crosses
// every entry of the named stage. Labels may name parameters in braces ("GNG {neurons}n").
// Every error is a pcb::ManifestError "<file>: <JSON pointer>: <what was expected>".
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

/// One method configuration of a stage, after grid/zip/sweep expansion.
struct StageConfig {
    std::string stage, method, label, pointer;
    const MethodInfo* info = nullptr;
    Params params;
};

struct DatasetConfig {
    std::string generator, label, pointer;
    std::string item;    // the item id (for pairs of views: "A+B")
    std::string view_a;  // pairs of views only (manifest "pairs"): the two item ids; A = target
    std::string view_b;
    const DatasetInfo* info = nullptr;
    Params params;
    std::string key;  // canonical JSON naming the item: generator, version, params, item(s)
    std::string key_a, key_b;  // pairs of views: the canonical keys of the single views
    bool is_view_pair() const { return !view_b.empty(); }
};

struct Run {
    size_t index = 0;  // position in the plan
    std::string run_id;
    DatasetConfig dataset;
    std::vector<StageConfig> stages;
    uint64_t data_seed = 0;    // from the manifest seed and the dataset item: shared across methods
    uint64_t data_seed_b = 0;  // pairs of views: view B's (view A's is data_seed)
    uint64_t seed = 0;         // Context::seed, from the manifest seed and the run id
    ojson axes;                // "dataset", "dataset.<param>", "<stage>", "<stage>.<param>", ...
};

struct Plan {
    std::string name, file, description;
    uint64_t seed = 0;
    ojson manifest;  // as read
    std::vector<std::string> stage_names;
    std::vector<std::string> axis_names;  // every axis key of the runs, in first-seen order
    std::vector<MetricSpec> metrics;
    std::vector<TableSpec> tables;
    std::vector<PlotSpec> plots;
    std::vector<Run> runs;
};

/// Reads, validates and expands a manifest file.
Plan load_plan(const std::string& path);
/// Same for an already parsed manifest (`file` names it in errors).
Plan make_plan(const ojson& manifest, const std::string& file);

/// Formats a value for labels and tables: strings as is, numbers in shortest round-trip form.
std::string format_value(const ojson& v);

/// Replaces "{key}" in `templ` by lookup(key); unknown keys are an error naming `where`.
std::string fill_braces(const std::string& templ, const ojson& values, const std::string& where);

}  // namespace pcb
