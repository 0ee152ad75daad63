// One run, start to record: its dataset item, its stages and metrics (harness/pipeline.hpp), and
// what went wrong if something did. Never throws for a failing method or metric: the record says
// `failed` (or `timeout` for an external command that ran out of time) with the error.
#pragma once

#include "harness/plan.hpp"

namespace pcb {

class DatasetCache;
class StageCache;

/// The record of `run`, its item from `items`, and its cloud-stage and detector outputs from
/// `stages` when given (harness/stage_cache.hpp; the record is the same either way).
ojson execute_run(const Plan& plan, const Run& run, int threads, DatasetCache& items,
                  StageCache* stages = nullptr);
/// Same, with the run's own item cache and no stage cache.
ojson execute_run(const Plan& plan, const Run& run, int threads);

}  // namespace pcb
