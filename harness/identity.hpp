// Identity: every rule that names or seeds something of a plan lives here, so that run ids,
// dataset keys, seeds and stage-cache keys cannot drift apart.
//
// - A dataset key is the canonical JSON of (generator, version, resolved params, item) — or of
//   the two items of a pair of views. Equal keys = the same data.
// - A run id is the first 16 hex digits of the SHA-256 of the canonical JSON of (dataset key,
//   manifest seed, each stage's (stage, method, version, resolved params, and for methods that
//   name files — external commands' scripts, models — each file's SHA-256: StageConfig::files)).
//   Labels, the order of keys in the manifest, the position of the run in the plan and the
//   metrics do not enter it: adding a metric scores the stored runs again (rescore) rather than
//   naming new runs. A record lists the metric entries (metric_entry) it was scored with.
// - Data seeds come from the manifest seed and a single view's key, so a view has one seed in
//   every run and every pair it is in. View B of an intrinsic pair (one item holding two views)
//   derives its seed from A's.
// - A stage's seed comes from its view's data seed and the stages up to and including it (the
//   chain key), never from later stages or the run id: runs that differ only later see the same
//   earlier outputs. The stage cache keys outputs by the same two things.
// - Shards split run ids by their first 8 hex digits, so a run's shard is the same everywhere.
// - View pairs of a sequence (a dataset entry's "pairs") are index pairs (A, B), A < B.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "harness/plan.hpp"

namespace pcb {

/// The key of one dataset item.
std::string dataset_key(const std::string& generator, int version, const Params& params,
                        const std::string& item);
/// The key of a pair of views (items a and b of one sequence).
std::string dataset_pair_key(const std::string& generator, int version, const Params& params,
                             const std::string& view_a, const std::string& view_b);

/// The canonical JSON of one stage configuration: the unit of run ids, chain keys and seeds.
std::string stage_chain_entry(const StageConfig& s);
/// The chain key after the first `count` stages of `stages`.
std::string chain_key(const std::vector<StageConfig>& stages, size_t count);

std::string run_id(const std::string& dataset_key, uint64_t manifest_seed,
                   const std::vector<StageConfig>& stages);
/// The canonical JSON of one metric entry (metric, version, resolved params): a record's
/// "metric_entries" lists those it holds the values of, so a new metric or a new version of
/// one is computed for the stored runs and nothing else is.
std::string metric_entry(const MetricSpec& m);
/// Seed of the view (or item) named by `key`.
uint64_t data_seed(uint64_t manifest_seed, const std::string& key);
/// The run's own seed (Run::seed).
uint64_t run_seed(uint64_t manifest_seed, const std::string& run_id);
/// View B's data seed: a pair of views' own, an intrinsic pair's derived from A's.
uint64_t view_b_seed(const Run& run);

/// Context::seed of a stage on a view with data seed `view_seed`, after `chain` (its chain key).
uint64_t stage_seed(uint64_t view_seed, const std::string& chain);
/// Seed of the fixed-count protocol applied to a detector's output.
uint64_t fixed_count_seed(uint64_t view_seed, const std::string& chain);
/// Context::seed of an aligner: it sees both views, so B's data seed enters it.
uint64_t aligner_seed(uint64_t seed_a, uint64_t seed_b, const std::string& chain);

/// The stage-cache key of a stage's output on a view: the view's data seed and the chain key.
std::string stage_cache_key(uint64_t view_seed, const std::string& chain);
/// The stage-cache key of a seed-free detector's detections (MethodInfo::seed_free) on a view,
/// before the fixed-count protocol: the chain before the detector (`chain_before`) and the
/// detector's entry without its fixed-count parameters, so every `keypoints`, `keypoint_order`
/// and `keypoint_padding` of one detector on one view shares one detection.
std::string detection_cache_key(uint64_t view_seed, const std::string& chain_before,
                                const StageConfig& detector);
/// Every key `run` may ask the stage cache for (cloud stages, detectors and descriptors, views A
/// and B).
std::vector<std::string> stage_cache_keys(const Run& run);

/// Shard of a run id: its first 8 hex digits modulo N.
int shard_of(const std::string& run_id, int shard_count);

/// Which views of a sequence are paired: exactly one of `gap` (views i, i + gap) or
/// `max_distance_m` (every i < j with min_distance_m <= |t_i - t_j| < max_distance_m); then
/// `limit` keeps that many, evenly spread.
struct PairRule {
    std::optional<size_t> gap;
    std::optional<double> max_distance_m, min_distance_m;
    std::optional<size_t> limit;
};
/// The (A, B) index pairs of `items` views; `positions` (the views' translations) are read only
/// by a distance rule.
std::vector<std::pair<size_t, size_t>> view_pairs(const PairRule& rule, size_t items,
                                                  const std::vector<Vec3d>& positions);

}  // namespace pcb
