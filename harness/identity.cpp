#include "harness/identity.hpp"

#include "core/error.hpp"
#include "core/hash.hpp"

namespace pcb {

std::string dataset_key(const std::string& generator, int version, const Params& params,
                        const std::string& item) {
    return json{{"generator", generator},
                {"version", version},
                {"params", params.identity_values()},
                {"item", item}}
        .dump();
}

std::string dataset_pair_key(const std::string& generator, int version, const Params& params,
                             const std::string& view_a, const std::string& view_b) {
    return json{{"generator", generator},
                {"version", version},
                {"params", params.identity_values()},
                {"pair", {view_a, view_b}}}
        .dump();
}

namespace {
json stage_json(const StageConfig& s) {
    json j = {{"stage", s.stage},
              {"method", s.method},
              {"version", s.info->version},
              {"params", s.params.identity_values()}};
    if (!s.files.empty()) j["files"] = s.files;  // only methods that name files have the key
    return j;
}
}  // namespace

std::string stage_chain_entry(const StageConfig& s) { return stage_json(s).dump(); }

std::string chain_key(const std::vector<StageConfig>& stages, size_t count) {
    std::string key;
    for (size_t i = 0; i < count && i < stages.size(); ++i) key += stage_chain_entry(stages[i]);
    return key;
}

std::string run_id(const std::string& dataset_key, uint64_t manifest_seed,
                   const std::vector<StageConfig>& stages) {
    // The canonical JSON {"dataset": key, "seed": seed, "stages": [...]} (sorted keys) written
    // directly: the key is already canonical JSON (dataset_key), so no parse of it per run.
    std::string canon = "{\"dataset\":" + dataset_key +
                        ",\"seed\":" + std::to_string(manifest_seed) + ",\"stages\":[";
    for (size_t i = 0; i < stages.size(); ++i)
        canon += (i ? "," : "") + stage_json(stages[i]).dump();
    return sha256_hex(canon + "]}").substr(0, 16);
}

std::string metric_entry(const MetricSpec& m) {
    return json{
        {"metric", m.name}, {"version", m.info->version}, {"params", m.params.identity_values()}}
        .dump();
}

uint64_t data_seed(uint64_t manifest_seed, const std::string& key) {
    return derive_seed(manifest_seed, key);
}

uint64_t run_seed(uint64_t manifest_seed, const std::string& run_id) {
    return derive_seed(manifest_seed, run_id);
}

uint64_t view_b_seed(const Run& run) {
    return run.dataset.is_view_pair() ? run.data_seed_b : derive_seed(run.data_seed, "/b");
}

uint64_t stage_seed(uint64_t view_seed, const std::string& chain) {
    return derive_seed(view_seed, chain);
}

uint64_t fixed_count_seed(uint64_t view_seed, const std::string& chain) {
    return derive_seed(view_seed, chain + "/fixed");
}

uint64_t aligner_seed(uint64_t seed_a, uint64_t seed_b, const std::string& chain) {
    return derive_seed(seed_a, chain + "/pair/" + std::to_string(seed_b));
}

std::string stage_cache_key(uint64_t view_seed, const std::string& chain) {
    return std::to_string(view_seed) + "|" + chain;
}

std::string detection_cache_key(uint64_t view_seed, const std::string& chain_before,
                                const StageConfig& detector) {
    json j = stage_json(detector);
    for (const auto& spec : fixed_count_params()) j["params"].erase(spec.name);
    return stage_cache_key(view_seed, chain_before + "detections:" + j.dump());
}

std::vector<std::string> stage_cache_keys(const Run& run) {
    std::vector<std::string> keys;
    std::string chain;
    for (const auto& s : run.stages) {
        if (chain_rank(s.info->kind()) > chain_rank(StageKind::descriptor))
            break;  // aligners are not cached, nor anything after them
        if (s.info->kind() == StageKind::detector && s.info->seed_free) {
            keys.push_back(detection_cache_key(run.data_seed, chain, s));
            keys.push_back(detection_cache_key(view_b_seed(run), chain, s));
        }
        chain += stage_chain_entry(s);
        keys.push_back(stage_cache_key(run.data_seed, chain));
        keys.push_back(stage_cache_key(view_b_seed(run), chain));
    }
    return keys;
}

int shard_of(const std::string& run_id, int shard_count) {
    return static_cast<int>(std::stoull(run_id.substr(0, 8), nullptr, 16) %
                            static_cast<uint64_t>(shard_count));
}

std::vector<std::pair<size_t, size_t>> view_pairs(const PairRule& rule, size_t items,
                                                  const std::vector<Vec3d>& positions) {
    std::vector<std::pair<size_t, size_t>> pairs;
    if (rule.gap) {
        for (size_t i = 0; i + *rule.gap < items; ++i) pairs.emplace_back(i, i + *rule.gap);
    } else if (rule.max_distance_m) {
        if (positions.size() != items)
            throw Error("view_pairs: " + std::to_string(positions.size()) + " positions for " +
                        std::to_string(items) + " items");
        for (size_t i = 0; i < items; ++i)
            for (size_t j = i + 1; j < items; ++j) {
                const double d = (positions[i] - positions[j]).norm();
                if (d < *rule.max_distance_m && d >= rule.min_distance_m.value_or(0.0))
                    pairs.emplace_back(i, j);
            }
    }
    if (rule.limit && pairs.size() > *rule.limit) {
        const size_t n = *rule.limit;
        std::vector<std::pair<size_t, size_t>> kept;
        for (size_t k = 0; k < n; ++k) kept.push_back(pairs[k * pairs.size() / n]);
        pairs.swap(kept);
    }
    return pairs;
}

}  // namespace pcb
