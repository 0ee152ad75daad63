// One run's stages and metrics: cloud stages (filters, upsamplers) on view A and, for pairs, on
// view B; then at most one detector, at most one descriptor, and any number of aligners chained
// (each starts from the previous one's answer); then every metric of the plan.
#pragma once

#include "core/registry.hpp"
#include "harness/manifest.hpp"

namespace pcb {

class StageCache;

/// Runs `run`'s stages on `item` and its metrics, filling record's timings_s, counts, metrics
/// and pool_stats. Throws pcb::Error naming the stage or metric that failed. With `cache`, cloud
/// stage and detector outputs come from (and go to) that plan-wide cache (harness/stage_cache.hpp);
/// the record is the same either way.
void run_pipeline(const Plan& plan, const Run& run, const DatasetItem& item, int threads,
                  ojson& record, StageCache* cache = nullptr);

}  // namespace pcb
