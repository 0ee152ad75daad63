#include "harness/manifest.hpp"

#include <algorithm>
#include <filesystem>
#include <set>

#include "core/fs.hpp"
#include "harness/content_files.hpp"
#include "harness/expand.hpp"
#include "harness/identity.hpp"
#include "harness/labels.hpp"
#include "harness/manifest_util.hpp"
#include "harness/report_claims.hpp"
#include "harness/specs.hpp"

namespace pcb {

using detail::check_keys;
using detail::fail;
using detail::pointer_token;

namespace {

struct Entry {  // one expanded entry of a stage or of the dataset list, before the sweep
    ojson raw;  // a copy: the entry may come from a temporary list
    std::string pointer, name;
    detail::Expanded expanded;
    std::vector<std::string>
        only;  // a method entry's "datasets": the labels it runs on (all if empty)
};

std::string default_label(const std::string& name, const detail::Expanded& e) {
    std::string label = name;
    for (const auto& k : e.varying)
        label += " " + k + "=" + format_value(ojson::parse(e.given[k].dump()));
    return label;
}

// "limits": {"wall_s": seconds, "memory_mb": MiB}, each optional and > 0.
RunLimits read_limits(const ojson& l, const std::string& file, const std::string& p) {
    if (!l.is_object()) fail(file, p, "expected an object {\"wall_s\": s, \"memory_mb\": MiB}");
    check_keys(l, {"wall_s", "memory_mb"}, file, p);
    RunLimits out;
    for (const auto& [key, field] :
         {std::pair{"wall_s", &out.wall_s}, {"memory_mb", &out.memory_mb}}) {
        if (!l.contains(key)) continue;
        const ojson& v = l[key];
        if (!v.is_number() || !(v.get<double>() > 0))
            fail(file, p + "/" + key, "expected a number > 0, got " + v.dump());
        *field = v.get<double>();
    }
    return out;
}

std::optional<RunLimits> entry_limits(const Entry& e, const std::string& file) {
    if (!e.raw.contains("limits")) return std::nullopt;
    return read_limits(e.raw["limits"], file, e.pointer + "/limits");
}

// A method or metric entry's "datasets": the dataset labels it applies to (empty: all).
std::vector<std::string> dataset_labels(const ojson& e, const std::string& file,
                                        const std::string& p) {
    std::vector<std::string> only;
    if (!e.contains("datasets")) return only;
    const ojson& l = e["datasets"];
    if (!l.is_array() || l.empty())
        fail(file, p + "/datasets",
             "expected a non-empty list of dataset labels (the datasets this entry applies to)");
    for (size_t j = 0; j < l.size(); ++j) {
        if (!l[j].is_string())
            fail(file, p + "/datasets/" + std::to_string(j), "expected a dataset label (a string)");
        only.push_back(l[j].get<std::string>());
    }
    return only;
}

// Every label of `only` (at `pointer`/datasets) names a dataset of the plan.
void check_labels(const std::vector<std::string>& only, const std::set<std::string>& labels,
                  const std::string& file, const std::string& pointer) {
    for (size_t j = 0; j < only.size(); ++j) {
        if (labels.count(only[j])) continue;
        std::string all;
        for (const auto& l : labels) all += (all.empty() ? "" : ", ") + l;
        fail(file, pointer + "/datasets/" + std::to_string(j),
             "no dataset is labelled '" + only[j] + "'; labels: " + all);
    }
}

// `single`: the list is the one entry of "dataset", whose pointer has no index.
std::vector<Entry> read_entries(const ojson& list, const std::string& key, const std::string& file,
                                const std::string& pointer, bool single = false) {
    if (!list.is_array() || list.empty())
        fail(file, pointer, "expected a non-empty list of {\"" + key + "\": ...} entries");
    std::vector<Entry> out;
    for (size_t i = 0; i < list.size(); ++i) {
        const std::string p = single ? pointer : pointer + "/" + std::to_string(i);
        const ojson& e = list[i];
        if (key == "generator")
            check_keys(e, {key, "label", "params", "grid", "zip", "pairs", "limits", "tags"}, file,
                       p);
        else
            check_keys(e, {key, "label", "params", "grid", "zip", "limits", "tags", "datasets"},
                       file, p);
        const std::vector<std::string> only =
            key == "method" ? dataset_labels(e, file, p) : std::vector<std::string>{};
        if (e.contains("tags")) {
            if (!e["tags"].is_object())
                fail(file, p + "/tags",
                     "expected an object {\"tag\": value} (axes of the reports)");
            for (const auto& [k, v] : e["tags"].items())
                if (k.empty() || !(v.is_string() || v.is_number() || v.is_boolean()))
                    fail(file, p + "/tags/" + detail::pointer_token(k),
                         "expected a string (braces name the entry's parameters), number or "
                         "boolean");
        }
        if (e.contains("limits")) read_limits(e["limits"], file, p + "/limits");
        if (!e.contains(key) || !e[key].is_string())
            fail(file, p + "/" + key, "expected the " + key + " name (a string)");
        const std::string name = e[key].get<std::string>();
        const std::vector<ParamSpec>* specs = nullptr;
        auto& reg = Registry::get();
        if (key == "method") {
            const MethodInfo* m = reg.method(name);
            if (!m)
                fail(file, p + "/method",
                     "unknown method '" + name + "'; known: " + known_names(reg.methods()));
            specs = &m->params;
        } else {
            const DatasetInfo* d = reg.dataset(name);
            if (!d)
                fail(file, p + "/generator",
                     "unknown dataset generator '" + name +
                         "'; known: " + known_names(reg.datasets()));
            specs = &d->params;
        }
        if (e.contains("label") && !e["label"].is_string())
            fail(file, p + "/label", "expected a string");
        for (auto& x : detail::expand_entry(e, *specs, file, p))
            out.push_back({e, p, name, x, only});
    }
    return out;
}

struct Sweep {
    std::vector<std::pair<std::string, std::vector<json>>> axes;  // "stage.param" -> values
    std::vector<json> combos;                                     // {"stage.param": value}
};

Sweep read_sweep(const ojson& m, const std::map<std::string, std::vector<Entry>>& entries,
                 const std::string& file) {
    Sweep s;
    s.combos.push_back(json::object());
    if (!m.contains("sweep")) return s;
    const ojson& sw = m["sweep"];
    if (!sw.is_object()) fail(file, "/sweep", "expected an object {\"stage.param\": [values]}");
    for (const auto& [key, values] : sw.items()) {
        const std::string p = "/sweep/" + pointer_token(key);
        const size_t dot = key.find('.');
        if (dot == std::string::npos)
            fail(file, p, "expected \"stage.param\" (or \"dataset.param\")");
        const std::string stage = key.substr(0, dot), name = key.substr(dot + 1);
        auto it = entries.find(stage);
        if (it == entries.end()) fail(file, p, "no stage named '" + stage + "'");
        if (!values.is_array() || values.empty())
            fail(file, p, "expected a non-empty list of values");
        std::vector<json> checked;
        for (size_t j = 0; j < values.size(); ++j)
            for (const auto& e : it->second) {
                const auto& specs = stage == "dataset" ? Registry::get().dataset(e.name)->params
                                                       : Registry::get().method(e.name)->params;
                json v = detail::check_value(specs, name, values[j], file,
                                             p + "/" + std::to_string(j), e.name);
                if (e.expanded.given.contains(name))
                    fail(file, p, "'" + name + "' is also set by " + e.pointer);
                if (checked.size() == j) checked.push_back(v);
            }
        s.axes.emplace_back(key, checked);
    }
    for (const auto& [key, values] : s.axes) {
        std::vector<json> next;
        for (const auto& c : s.combos)
            for (const auto& v : values) {
                json d = c;
                d[key] = v;
                next.push_back(d);
            }
        s.combos = next;
    }
    return s;
}

// Resolves an entry with the sweep values of its stage applied.
json resolved_given(const Entry& e, const std::string& stage, const json& combo) {
    json given = e.expanded.given;
    for (const auto& [key, value] : combo.items())
        if (key.compare(0, stage.size() + 1, stage + ".") == 0)
            given[key.substr(stage.size() + 1)] = value;
    return given;
}

ojson param_axes(const Params& p) { return ojson::parse(p.values().dump()); }

// An entry's "tags", strings with their braces filled from the entry's resolved parameters.
ojson entry_tags(const Entry& e, const ojson& values, const std::string& file) {
    ojson tags = ojson::object();
    if (!e.raw.contains("tags")) return tags;
    for (const auto& [k, v] : e.raw["tags"].items()) {
        const std::string where = file + ": " + e.pointer + "/tags/" + detail::pointer_token(k);
        if (!v.is_string()) {
            tags[k] = v;
            continue;
        }
        const std::string text = v.get<std::string>();
        // Exactly one "{param}": the parameter's own value (a number stays a number, so that
        // "where" can compare it); else the filled text.
        if (text.size() > 2 && text.front() == '{' && text.back() == '}' &&
            text.find('{', 1) == std::string::npos) {
            fill_braces(text, values, where);  // names a parameter of the entry
            tags[k] = values[text.substr(1, text.size() - 2)];
        } else {
            tags[k] = fill_braces(text, values, where);
        }
    }
    return tags;
}

StageConfig make_stage(const Entry& e, const std::string& stage, const json& combo,
                       const std::string& file, const PlanOrigin& origin) {
    StageConfig c;
    c.stage = stage, c.method = e.name, c.pointer = e.pointer;
    c.info = Registry::get().method(e.name);
    c.params =
        resolve_params(c.info->params, resolved_given(e, stage, combo), file + ": " + e.pointer);
    c.files =
        named_file_hashes(c.info->params, c.params, origin, file + ": " + e.pointer + "/params");
    c.limits = entry_limits(e, file);
    ojson values = param_axes(c.params);
    values["method"] = c.method;
    c.label = e.raw.contains("label") ? fill_braces(e.raw["label"].get<std::string>(), values,
                                                    file + ": " + e.pointer + "/label")
                                      : default_label(e.name, e.expanded);
    c.tags = entry_tags(e, values, file);
    return c;
}

// The (A, B) item index pairs that a dataset entry's "pairs" object asks for.
std::vector<std::pair<size_t, size_t>> read_view_pairs(const Entry& e, const DatasetInfo& info,
                                                       const Params& params,
                                                       const std::vector<std::string>& items,
                                                       const std::string& file) {
    const ojson& spec = e.raw["pairs"];
    const std::string p = e.pointer + "/pairs";
    check_keys(spec, {"gap", "max_distance_m", "min_distance_m", "limit"}, file, p);
    auto number = [&](const char* key, bool integer, double min) -> std::optional<double> {
        if (!spec.contains(key)) return std::nullopt;
        const ojson& v = spec[key];
        if (!v.is_number() || (integer && !v.is_number_integer()) || v.get<double>() < min)
            fail(file, p + "/" + key,
                 std::string("expected ") + (integer ? "an integer" : "a number") +
                     " >= " + format_value(ojson(min)) + ", got " + v.dump());
        return v.get<double>();
    };
    PairRule rule;
    const auto gap = number("gap", true, 1), limit = number("limit", true, 1);
    if (gap) rule.gap = static_cast<size_t>(*gap);
    if (limit) rule.limit = static_cast<size_t>(*limit);
    rule.max_distance_m = number("max_distance_m", false, 0);
    rule.min_distance_m = number("min_distance_m", false, 0);
    if (rule.min_distance_m && !rule.max_distance_m)
        fail(file, p + "/min_distance_m", "goes with \"max_distance_m\"");
    if (rule.gap.has_value() == rule.max_distance_m.has_value())
        fail(file, p, "expected exactly one of \"gap\" (views i, i+gap) or \"max_distance_m\"");
    if (!info.is_sequence())
        fail(file, p,
             "generator '" + info.name +
                 "' is not a sequence of posed views, so its items cannot be paired");
    std::vector<Vec3d> positions;
    if (rule.max_distance_m) {
        const auto poses = info.poses(params);
        if (poses.size() != items.size())
            throw Error("dataset generator '" + info.name + "': poses() gave " +
                        std::to_string(poses.size()) + " poses for " +
                        std::to_string(items.size()) + " items");
        for (const auto& T : poses) positions.push_back(T.translation());
    }
    const auto pairs = view_pairs(rule, items.size(), positions);
    if (pairs.empty())
        fail(file, p, "gives no pairs of the " + std::to_string(items.size()) + " items");
    return pairs;
}

std::vector<DatasetConfig> make_datasets(const Entry& e, const json& combo,
                                         const std::string& file) {
    const DatasetInfo* info = Registry::get().dataset(e.name);
    DatasetConfig c;
    c.generator = e.name, c.pointer = e.pointer, c.info = info;
    c.limits = entry_limits(e, file);
    c.params =
        resolve_params(info->params, resolved_given(e, "dataset", combo), file + ": " + e.pointer);
    ojson values = param_axes(c.params);
    values["generator"] = c.generator;
    c.label = e.raw.contains("label") ? fill_braces(e.raw["label"].get<std::string>(), values,
                                                    file + ": " + e.pointer + "/label")
                                      : default_label(e.name, e.expanded);
    c.tags = entry_tags(e, values, file);
    const auto items = info->items(c.params);
    auto key_of = [&](const std::string& item) {
        return dataset_key(c.generator, info->version, c.params, item);
    };
    std::vector<DatasetConfig> out;
    if (!e.raw.contains("pairs")) {
        for (const auto& item : items) {
            DatasetConfig d = c;
            d.item = item;
            d.key = key_of(item);
            out.push_back(d);
        }
        return out;
    }
    for (const auto& [a, b] : read_view_pairs(e, *info, c.params, items, file)) {
        DatasetConfig d = c;
        d.view_a = items[a], d.view_b = items[b];
        d.item = d.view_a + "+" + d.view_b;
        d.key_a = key_of(d.view_a), d.key_b = key_of(d.view_b);
        d.key = dataset_pair_key(c.generator, info->version, c.params, d.view_a, d.view_b);
        out.push_back(d);
    }
    return out;
}

void add_run(Plan& plan, const DatasetConfig& d, const std::vector<StageConfig>& stages,
             const std::string& file, std::map<std::string, std::vector<std::string>>& seen,
             std::map<std::string, std::string>& tag_axes) {
    Run r;
    r.index = plan.runs.size();
    r.dataset = d;
    r.stages = stages;
    r.run_id = run_id(d.key, plan.seed, stages);
    std::vector<std::string> where = {d.pointer};
    for (const auto& s : stages) where.push_back(s.pointer);
    if (auto [it, fresh] = seen.emplace(r.run_id, where); !fresh) {
        // Blame the first entry that differs from the earlier run's (or the entry itself when one
        // entry expands to the same configuration twice, e.g. a repeated grid value).
        size_t k = 0;
        while (k + 1 < where.size() && where[k] == it->second[k]) ++k;
        if (where[k] == it->second[k]) k = where.size() - 1;
        fail(file, where[k],
             "gives the same run as " + it->second[k] +
                 " (same method and resolved parameters; labels do not make runs differ)");
    }
    r.data_seed = data_seed(plan.seed, d.is_view_pair() ? d.key_a : d.key);
    if (d.is_view_pair()) r.data_seed_b = data_seed(plan.seed, d.key_b);
    r.seed = run_seed(plan.seed, r.run_id);
    // Limits: an entry's replace the top-level ones; the largest of the run's entries applies.
    r.limits = plan.limits;
    std::vector<std::optional<RunLimits>> own = {d.limits};
    for (const auto& s : stages) own.push_back(s.limits);
    bool wall = false, memory = false;
    for (const auto& l : own) {
        if (!l) continue;
        if (l->wall_s > 0)
            r.limits.wall_s = wall ? std::max(r.limits.wall_s, l->wall_s) : l->wall_s;
        if (l->memory_mb > 0)
            r.limits.memory_mb = memory ? std::max(r.limits.memory_mb, l->memory_mb) : l->memory_mb;
        wall = wall || l->wall_s > 0, memory = memory || l->memory_mb > 0;
    }
    r.axes["dataset"] = d.label;
    r.axes["dataset.generator"] = d.generator;
    r.axes["dataset.item"] = d.item;
    const ojson dataset_params = param_axes(d.params);  // named: items() of a temporary dangles
    for (const auto& [k, v] : dataset_params.items()) r.axes["dataset." + k] = v;
    for (const auto& s : stages) {
        r.axes[s.stage] = s.label;
        r.axes[s.stage + ".method"] = s.method;
        const ojson stage_params = param_axes(s.params);
        for (const auto& [k, v] : stage_params.items()) r.axes[s.stage + "." + k] = v;
    }
    // Tags: axes of the reports only (not in the run id: they do not change results).
    std::set<std::string> own_tags;
    auto add_tags = [&](const ojson& tags, const std::string& pointer) {
        for (const auto& [k, v] : tags.items()) {
            const std::string at = pointer + "/tags/" + detail::pointer_token(k);
            if (r.axes.contains(k) && !own_tags.count(k))
                fail(file, at,
                     "tag '" + k + "' has the name of an axis of the run; choose another name");
            if (!own_tags.insert(k).second)
                fail(file, at, "tag '" + k + "' is set by two entries of the same run");
            tag_axes.emplace(k, at);
            r.axes[k] = v;
        }
    };
    add_tags(d.tags, d.pointer);
    for (const auto& s : stages) add_tags(s.tags, s.pointer);
    plan.runs.push_back(std::move(r));
}

// Cloud stages first, then at most one detector, at most one descriptor (after the detector),
// then aligners (chain_rank): the order in which the pipeline chains them (harness/pipeline.hpp).
void check_chain(const std::vector<StageConfig>& stages, const std::string& file) {
    int last = 0;
    bool detector = false, descriptor = false;
    for (const auto& s : stages) {
        const int rank = chain_rank(s.info->kind());
        const std::string kind = to_string(s.info->kind());
        if (rank < last)
            fail(file, s.pointer + "/method",
                 "a " + kind + " cannot follow a " +
                     (last == 3   ? "registration"
                      : last == 2 ? "descriptor"
                                  : "detector") +
                     " stage; order the stages: filters/upsamplers, detector, descriptor, "
                     "aligners");
        if ((rank == 1 && detector) || (rank == 2 && descriptor))
            fail(file, s.pointer + "/method", "a run has at most one " + kind + " stage");
        if (rank == 2 && !detector)
            fail(file, s.pointer + "/method",
                 "a descriptor needs a detector stage before it (keypoints to describe)");
        detector |= rank == 1, descriptor |= rank == 2;
        last = rank;
    }
}

std::vector<MetricSpec> read_metrics(const ojson& m, const std::string& file) {
    if (!m.contains("metrics") || !m["metrics"].is_array() || m["metrics"].empty())
        fail(file, "/metrics",
             "expected a non-empty list of metric names or {\"metric\", \"params\"}");
    std::vector<MetricSpec> out;
    auto& reg = Registry::get();
    for (size_t i = 0; i < m["metrics"].size(); ++i) {
        const ojson& e = m["metrics"][i];
        const std::string p = "/metrics/" + std::to_string(i);
        ojson given = ojson::object();
        std::string name;
        if (e.is_string()) {
            name = e.get<std::string>();
        } else {
            check_keys(e, {"metric", "params", "datasets"}, file, p);
            if (!e.contains("metric") || !e["metric"].is_string())
                fail(file, p + "/metric", "expected the metric name");
            name = e["metric"].get<std::string>();
            if (e.contains("params")) given = e["params"];
        }
        const MetricInfo* info = reg.metric(name);
        if (!info)
            fail(file, e.is_string() ? p : p + "/metric",
                 "unknown metric '" + name + "'; known: " + known_names(reg.metrics()));
        json params = json::object();
        if (!given.is_object()) fail(file, p + "/params", "expected an object");
        for (const auto& [k, v] : given.items())
            params[k] = detail::check_value(info->params, k, v, file,
                                            p + "/params/" + pointer_token(k), name);
        out.push_back({name, info, resolve_params(info->params, params, file + ": " + p),
                       e.is_object() ? dataset_labels(e, file, p) : std::vector<std::string>{}, p});
    }
    return out;
}

}  // namespace

PlanOrigin origin_of(const std::string& manifest_file) {
    namespace fs = std::filesystem;
    std::error_code ec;
    return {fs::absolute(fs::path(manifest_file).parent_path(), ec).lexically_normal().string(),
            fs::current_path(ec).string()};
}

Plan make_plan(const ojson& m, const std::string& file, const std::optional<PlanOrigin>& origin) {
    check_keys(m,
               {"name", "seed", "description", "dataset", "datasets", "stages", "sweep", "metrics",
                "tables", "plots", "claims", "limits"},
               file, "");
    Plan plan;
    plan.file = file;
    plan.origin = origin ? *origin : origin_of(file);
    plan.manifest = m;
    if (!m.contains("name") || !m["name"].is_string() || m["name"].get<std::string>().empty())
        fail(file, "/name", "expected the experiment name (a non-empty string)");
    plan.name = m["name"].get<std::string>();
    for (char c : plan.name)
        if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.'))
            fail(file, "/name",
                 "use letters, digits, '_', '-' and '.' only (it names the results folder)");
    if (m.contains("seed")) {
        const ojson& seed = m["seed"];
        if (!seed.is_number_integer() || (!seed.is_number_unsigned() && seed.get<int64_t>() < 0))
            fail(file, "/seed", "expected a non-negative integer, got " + seed.dump());
        plan.seed = m["seed"].get<uint64_t>();
    }
    if (m.contains("limits")) plan.limits = read_limits(m["limits"], file, "/limits");
    if (m.contains("description")) {
        if (!m["description"].is_string()) fail(file, "/description", "expected a string");
        plan.description = m["description"].get<std::string>();
    }
    if (m.contains("dataset") == m.contains("datasets"))
        fail(file, "/dataset",
             "expected exactly one of \"dataset\" (an entry) or \"datasets\" (a list)");
    std::map<std::string, std::vector<Entry>> entries;
    entries["dataset"] =
        m.contains("dataset")
            ? read_entries(ojson::array({m["dataset"]}), "generator", file, "/dataset", true)
            : read_entries(m["datasets"], "generator", file, "/datasets");
    if (!m.contains("stages") || !m["stages"].is_object() || m["stages"].empty())
        fail(file, "/stages",
             "expected an object {stage name: [method entries]} with at least one stage");
    for (const auto& [stage, list] : m["stages"].items()) {
        if (stage == "dataset" || stage.find('.') != std::string::npos || stage.empty())
            fail(file, "/stages/" + pointer_token(stage),
                 "stage names may not be 'dataset' or contain '.'");
        plan.stage_names.push_back(stage);
        entries[stage] = read_entries(list, "method", file, "/stages/" + pointer_token(stage));
    }
    plan.metrics = read_metrics(m, file);
    const Sweep sweep = read_sweep(m, entries, file);

    std::map<std::string, std::vector<std::string>> seen;
    std::map<std::string, std::string> tag_axes;  // tag -> the pointer of an entry setting it
    std::set<std::string> labels;                 // every dataset label
    for (const auto& combo : sweep.combos) {
        // A stage configuration depends on its entry and the sweep's combination only: made once
        // per combination (on first use, so errors come in the same order), not once per item.
        std::vector<std::vector<std::optional<StageConfig>>> made(plan.stage_names.size());
        for (size_t s = 0; s < plan.stage_names.size(); ++s)
            made[s].resize(entries[plan.stage_names[s]].size());
        for (const auto& de : entries["dataset"])
            for (const auto& d : make_datasets(de, combo, file)) {
                labels.insert(d.label);
                std::vector<StageConfig> stages;
                // Odometer over the stages: the first stage's entries vary slowest.
                std::vector<size_t> pos(plan.stage_names.size(), 0);
                while (true) {
                    stages.clear();
                    for (size_t s = 0; s < plan.stage_names.size(); ++s) {
                        auto& c = made[s][pos[s]];
                        if (!c)
                            c = make_stage(entries[plan.stage_names[s]][pos[s]],
                                           plan.stage_names[s], combo, file, plan.origin);
                        stages.push_back(*c);
                    }
                    bool applies = true;  // every entry whose "datasets" lists this label
                    for (size_t s = 0; s < plan.stage_names.size(); ++s) {
                        const auto& only = entries[plan.stage_names[s]][pos[s]].only;
                        if (!only.empty() &&
                            std::find(only.begin(), only.end(), d.label) == only.end())
                            applies = false;
                    }
                    check_chain(stages, file);
                    if (applies) add_run(plan, d, stages, file, seen, tag_axes);
                    size_t s = plan.stage_names.size();
                    while (s > 0 && ++pos[s - 1] == entries[plan.stage_names[s - 1]].size())
                        pos[--s] = 0;
                    if (s == 0) break;
                }
            }
    }
    for (const auto& stage : plan.stage_names)
        for (const auto& e : entries[stage]) check_labels(e.only, labels, file, e.pointer);
    for (const auto& m : plan.metrics) check_labels(m.only, labels, file, m.pointer);
    std::set<std::string> names;
    for (const auto& r : plan.runs)
        for (const auto& [k, v] : r.axes.items())
            if (names.insert(k).second) plan.axis_names.push_back(k);
    // A tag may not be another run's axis either (a tag "detector.radius_m" on one detector
    // would pass for another detector's parameter).
    for (const auto& r : plan.runs) {
        std::set<std::string> tags_of_run;
        for (const auto& s : r.stages)
            for (const auto& [k, v] : s.tags.items()) tags_of_run.insert(k);
        for (const auto& [k, v] : r.dataset.tags.items()) tags_of_run.insert(k);
        for (const auto& [k, v] : r.axes.items())
            if (!tags_of_run.count(k) && tag_axes.count(k))
                fail(file, tag_axes[k],
                     "tag '" + k + "' has the name of an axis of other runs; choose another name");
    }
    detail::read_report_specs(m, file, plan);
    check_report_cells(plan);  // reference and claim cells exist, before any run
    return plan;
}

Plan load_plan(const std::string& path, const std::optional<PlanOrigin>& origin) {
    const std::string text = read_file(path);
    ojson m;
    // A key given twice in one object would silently keep the last value (a second "tables"
    // hides the first): an error, named by the object's JSON pointer.
    struct Frame {
        std::set<std::string> keys;
        std::string pointer, key;  // key: the last key read (names a nested object)
        bool array = false;
        size_t index = 0;
    };
    std::vector<Frame> stack;
    std::string duplicate;
    auto child_pointer = [&]() -> std::string {
        if (stack.empty()) return "";
        const Frame& f = stack.back();
        return f.pointer + "/" + (f.array ? std::to_string(f.index) : detail::pointer_token(f.key));
    };
    const ojson::parser_callback_t check_keys_once = [&](int, ojson::parse_event_t event,
                                                         ojson& parsed) {
        using E = ojson::parse_event_t;
        if (event == E::object_start || event == E::array_start) {
            stack.push_back({{}, child_pointer(), "", event == E::array_start, 0});
        } else if (event == E::key) {
            Frame& f = stack.back();
            f.key = parsed.get<std::string>();
            if (!f.keys.insert(f.key).second && duplicate.empty())
                duplicate = (f.pointer.empty() ? std::string("the top level") : f.pointer) +
                            ": key \"" + f.key + "\" appears twice; merge the two";
        } else if (event == E::object_end || event == E::array_end) {
            stack.pop_back();
            if (!stack.empty() && stack.back().array) ++stack.back().index;
        } else if (event == E::value && !stack.empty() && stack.back().array) {
            ++stack.back().index;
        }
        return true;
    };
    try {
        m = ojson::parse(text, check_keys_once);
    } catch (const ojson::parse_error& e) {
        size_t line = 1, col = 1;
        for (size_t i = 0; i + 1 < e.byte && i < text.size(); ++i)
            text[i] == '\n' ? (++line, col = 1) : ++col;
        throw ManifestError(path + ": line " + std::to_string(line) + ", column " +
                            std::to_string(col) + ": invalid JSON (" + e.what() + ")");
    } catch (const ojson::exception& e) {  // e.g. a number beyond double's range (fuzz_manifest)
        throw ManifestError(path + ": invalid JSON (" + e.what() + ")");
    }
    if (!duplicate.empty()) throw ManifestError(path + ": " + duplicate);
    return make_plan(m, path, origin);
}

}  // namespace pcb
