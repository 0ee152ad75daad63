// One run, start to record: its dataset item, its stages and metrics (harness/pipeline.hpp), and
// what went wrong if something did. Never throws for a failing method or metric: the record says
// `failed` (or `timeout` for an external command that ran out of time) with the error.
#pragma once

#include "harness/plan.hpp"
#include "harness/record.hpp"

namespace pcb {

class DatasetCache;
class StageCache;

struct ExecOptions {
    int threads = 1;            // Context::threads of the stages and metrics
    std::string out_dir;        // results folder: where --keep-outputs keeps the outputs
    bool keep_outputs = false;  // keep the chain's outputs (harness/outputs.hpp) in the record
};

/// The record of `run`, its item from `items`, and its cloud-stage and detector outputs from
/// `stages` when given (harness/stage_cache.hpp; the record is the same either way).
RunRecord execute_run(const Plan& plan, const Run& run, const ExecOptions& options,
                      DatasetCache& items, StageCache* stages = nullptr);
/// Same, with the run's own item cache and no stage cache.
RunRecord execute_run(const Plan& plan, const Run& run, int threads);

/// The record of a run that ended without its own record (its worker crashed or was killed at a
/// limit): `status` (crashed, timeout, out_of_memory) and `error`, the rest as execute_run's.
RunRecord failure_record(const Plan& plan, const Run& run, const std::string& status,
                         const std::string& error, int threads, const std::string& start_iso);

/// `stored` (a record of `run` with status ok) with the plan's metrics it lacks computed
/// (pipeline.hpp missing_metrics): from its kept outputs when it has them (harness/outputs.hpp),
/// else by running its stages again (their stored counts and timings are kept; the stages' times
/// that a timing metric reads are the stored ones). Every value the record held stays as it
/// was; "rescored" lists what was added and from where. A failure gives status failed with the
/// error, so the run is run afresh on resume.
RunRecord rescore_run(const Plan& plan, const Run& run, RunRecord stored,
                      const ExecOptions& options, DatasetCache& items,
                      StageCache* stages = nullptr);

}  // namespace pcb
