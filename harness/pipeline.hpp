// One run's stages and metrics: cloud stages (filters, upsamplers) on view A and, for pairs, on
// view B; then at most one detector, at most one descriptor, and any number of aligners chained
// (each starts from the previous one's answer); then every metric of the plan.
#pragma once

#include <map>
#include <optional>

#include "core/registry.hpp"
#include "core/stage.hpp"
#include "harness/manifest.hpp"
#include "harness/record.hpp"

namespace pcb {

class StageCache;

/// What a run's stages leave for its metrics: view A's final cloud (and B's, for pairs), the
/// keypoints of each view after the detector (and descriptor), the last aligner's answer, and
/// each stage's own wall time. Kept on disk with --keep-outputs (harness/outputs.hpp), so a
/// metric added later is computed without running the stages again.
struct ChainOutputs {
    Cloud pred;
    std::optional<Cloud> cloud_b;
    std::optional<Keypoints> kp_a, kp_b;
    std::optional<Alignment> alignment;
    std::map<std::string, double> stage_time_s;
};

/// Runs `run`'s stages on `item`, filling record's timings_s and counts. Throws pcb::Error
/// naming the stage that failed. With `cache`, cloud stage and detector outputs come from (and
/// go to) that plan-wide cache (harness/stage_cache.hpp); the outputs are the same either way.
ChainOutputs run_chain(const Run& run, const DatasetItem& item, int threads, RunRecord& record,
                       StageCache* cache = nullptr);

/// Computes `metrics` on the chain's outputs into record's metrics and pool_stats (merged with
/// what the record holds) and lists each in record's metric_entries (identity.hpp
/// metric_entry). Throws pcb::Error naming the metric that failed.
void score(const Run& run, const DatasetItem& item, const ChainOutputs& out, int threads,
           const std::vector<const MetricSpec*>& metrics, RunRecord& record);

/// Every metric of the plan.
std::vector<const MetricSpec*> all_metrics(const Plan& plan, const Run& run);
/// The plan's metrics that `record` does not list in its metric_entries (all of them for a
/// record without the list).
std::vector<const MetricSpec*> missing_metrics(const Plan& plan, const Run& run,
                                               const RunRecord& record);

/// run_chain, then score with every metric of the plan.
void run_pipeline(const Plan& plan, const Run& run, const DatasetItem& item, int threads,
                  RunRecord& record, StageCache* cache = nullptr);

}  // namespace pcb
