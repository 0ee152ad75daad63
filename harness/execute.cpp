#include "harness/execute.hpp"

#include "core/process.hpp"
#include "core/stopwatch.hpp"
#include "harness/dataset_cache.hpp"
#include "harness/pipeline.hpp"
#include "harness/provenance.hpp"
#include "harness/store.hpp"

namespace pcb {

namespace {

ojson base_record(const Plan& plan, const Run& run) {
    ojson r;
    r["schema"] = kRecordSchema;
    r["run_id"] = run.run_id;
    r["experiment"] = plan.name;
    r["index"] = run.index;
    r["status"] = "ok";
    r["error"] = nullptr;
    r["axes"] = run.axes;
    r["metrics"] = ojson::object();
    r["timings_s"] = ojson::object();
    r["counts"] = ojson::object();
    r["seed"] = run.seed;
    r["data_seed"] = run.data_seed;
    if (run.dataset.is_view_pair()) r["data_seed_b"] = run.data_seed_b;
    return r;
}

}  // namespace

ojson execute_run(const Plan& plan, const Run& run, int threads, DatasetCache& cache,
                  StageCache* stages) {
    const std::string start = utc_now_iso();
    ojson record = base_record(plan, run);
    try {
        const auto t0 = Clock::now();
        std::shared_ptr<const DatasetItem> item = cache.get(run);
        record["timings_s"]["dataset"] = seconds_since(t0);
        run_pipeline(plan, run, *item, threads, record, stages);
    } catch (const ProcessError& e) {
        // An external method's command (methods/external): what it printed goes into the record;
        // a timeout has its own status (rerun on resume like any status other than ok).
        record["status"] = e.timed_out() ? "timeout" : "failed";
        record["error"] = e.what();
        record["process"] = {{"command", e.command()},    {"exit_status", e.exit_status()},
                             {"signal", e.signal()},      {"timed_out", e.timed_out()},
                             {"stdout", e.stdout_tail()}, {"stderr", e.stderr_tail()}};
    } catch (const std::exception& e) {
        record["status"] = "failed";
        record["error"] = e.what();
    }
    record["provenance"] = provenance(threads, run.seed, start, utc_now_iso());
    return record;
}

ojson execute_run(const Plan& plan, const Run& run, int threads) {
    DatasetCache cache({&run});
    return execute_run(plan, run, threads, cache);
}

}  // namespace pcb
