#include "harness/execute.hpp"

#include "core/process.hpp"
#include "core/stopwatch.hpp"
#include "harness/dataset_cache.hpp"
#include "harness/outputs.hpp"
#include "harness/pipeline.hpp"
#include "harness/provenance.hpp"
#include "harness/store.hpp"

namespace pcb {

namespace {

RunRecord base_record(const Plan& plan, const Run& run) {
    RunRecord r;
    r.run_id = run.run_id;
    r.experiment = plan.name;
    r.index = run.index;
    r.axes = run.axes;
    r.seed = run.seed;
    r.data_seed = run.data_seed;
    if (run.dataset.is_view_pair()) r.data_seed_b = run.data_seed_b;
    return r;
}

// Runs `body`; a failing method or metric becomes the record's status and error. An external
// method's command (methods/external) keeps what it printed; a timeout has its own status
// (rerun on resume like any status other than ok).
template <class Body>
void recording_failure(RunRecord& record, Body body) {
    try {
        body();
    } catch (const ProcessError& e) {
        record.fail(e.timed_out() ? status::timeout : status::failed, e.what());
        record.process = process_info(e.command(), e.exit_status(), e.signal(), e.timed_out(),
                                      e.stdout_tail(), e.stderr_tail());
    } catch (const std::exception& e) {
        record.fail(status::failed, e.what());
    }
}

}  // namespace

RunRecord execute_run(const Plan& plan, const Run& run, const ExecOptions& opt, DatasetCache& cache,
                      StageCache* stages) {
    const std::string start = utc_now_iso();
    RunRecord record = base_record(plan, run);
    recording_failure(record, [&] {
        const auto t0 = Clock::now();
        std::shared_ptr<const DatasetItem> item = cache.get(run);
        record.timings_s.set("dataset", seconds_since(t0));
        const ChainOutputs out = run_chain(run, *item, opt.threads, record, stages);
        score(run, *item, out, opt.threads, all_metrics(plan, run), record);
        if (opt.keep_outputs) record.outputs = store_outputs(opt.out_dir, out);
    });
    record.provenance = provenance(opt.threads, run.seed, start, utc_now_iso());
    return record;
}

RunRecord failure_record(const Plan& plan, const Run& run, const std::string& status,
                         const std::string& error, int threads, const std::string& start_iso) {
    RunRecord record = base_record(plan, run);
    record.fail(status, error);
    record.provenance = provenance(threads, run.seed, start_iso, utc_now_iso());
    return record;
}

RunRecord execute_run(const Plan& plan, const Run& run, int threads) {
    DatasetCache cache({&run});
    ExecOptions opt;
    opt.threads = threads;
    return execute_run(plan, run, opt, cache);
}

RunRecord rescore_run(const Plan& plan, const Run& run, RunRecord record, const ExecOptions& opt,
                      DatasetCache& cache, StageCache* stages) {
    const auto metrics = missing_metrics(plan, run, record);
    if (metrics.empty()) return record;
    const std::string at = utc_now_iso();
    std::vector<std::string> names;
    for (const MetricSpec* m : metrics) names.push_back(m->name);
    bool from_outputs = false;
    std::string why;
    recording_failure(record, [&] {
        std::shared_ptr<const DatasetItem> item = cache.get(run);
        std::optional<ChainOutputs> out = load_outputs(opt.out_dir, record, why);
        from_outputs = out.has_value();
        if (!out) {
            RunRecord scratch;
            out = run_chain(run, *item, opt.threads, scratch, stages);
            // The stages' times a timing metric reads are the stored run's own.
            for (auto& [stage, t] : out->stage_time_s)
                if (const auto stored = record.timings_s.get(stage)) t = *stored;
            if (opt.keep_outputs) record.outputs = store_outputs(opt.out_dir, *out);
        }
        score(run, *item, *out, opt.threads, metrics, record);
    });
    if (!record.ok()) record.error = "rescore: " + record.error.value_or("");
    if (!record.rescored.is_array()) record.rescored = ojson::array();
    record.rescored.push_back(rescore_note(at, names, from_outputs, why));
    return record;
}

}  // namespace pcb
