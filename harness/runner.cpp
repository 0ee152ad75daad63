#include "harness/runner.hpp"

#include <atomic>
#include <mutex>
#include <thread>

#include "core/error.hpp"
#include "core/stopwatch.hpp"
#include "harness/claims.hpp"
#include "harness/dataset_cache.hpp"
#include "harness/execute.hpp"
#include "harness/identity.hpp"
#include "harness/pipeline.hpp"
#include "harness/progress.hpp"
#include "harness/stage_cache.hpp"
#include "harness/store.hpp"

namespace pcb {

RunSummary run_plan(const Plan& plan, const RunOptions& opt) {
    if (opt.shard_count < 1 || opt.shard_index < 0 || opt.shard_index >= opt.shard_count)
        throw Error("--shard " + std::to_string(opt.shard_index) + "/" +
                    std::to_string(opt.shard_count) + ": expected I/N with 0 <= I < N");
    RunSummary summary;
    summary.planned = plan.runs.size();
    save_manifest(opt.out_dir, plan);
    const auto stored = load_records(opt.out_dir, true);
    struct Job {
        const Run* run;
        const ojson* stored;  // rescore: the stored ok record that lacks metrics
    };
    std::vector<Job> jobs_todo;
    for (const auto& r : plan.runs) {
        if (shard_of(r.run_id, opt.shard_count) != opt.shard_index) continue;
        ++summary.in_shard;
        auto it = stored.find(r.run_id);
        const bool ok = it != stored.end() && it->second.value("status", "") == "ok";
        if ((opt.resume || opt.rescore_only) && ok) {
            if (missing_metrics(plan, it->second).empty()) {
                ++summary.skipped;
                continue;
            }
            jobs_todo.push_back({&r, &it->second});
            continue;
        }
        if (opt.rescore_only) {
            ++summary.unrun;
            continue;
        }
        jobs_todo.push_back({&r, nullptr});
    }
    std::vector<const Run*> todo;
    for (const auto& j : jobs_todo) todo.push_back(j.run);
    DatasetCache cache(todo);
    StageCache stages;  // one GNG network per view for every later stage of the table, ...
    for (const Run* r : todo)
        for (const auto& k : stage_cache_keys(*r)) stages.expect(k);
    Progress progress(todo.size(), summary.skipped, opt.progress);
    std::atomic<size_t> next{0};
    std::mutex count_mutex;
    RunClaims claims(opt.out_dir);
    auto release = [&](const Job& job) {
        cache.release(*job.run);
        for (const auto& k : stage_cache_keys(*job.run)) stages.release(k);
    };
    ExecOptions exec;
    exec.threads = opt.threads;
    exec.out_dir = opt.out_dir;
    exec.keep_outputs = opt.keep_outputs;
    auto worker = [&] {
        for (size_t i = next++; i < jobs_todo.size(); i = next++) {
            const Job& job = jobs_todo[i];
            const Run& run = *job.run;
            if (opt.stop && opt.stop->load()) {
                release(job);
                std::lock_guard<std::mutex> lock(count_mutex);
                ++summary.not_started;
                continue;
            }
            // Another process sharing the folder has it, or finished it since we looked.
            const bool mine = claims.try_claim(run.run_id);
            if (!mine || (opt.resume && !job.stored && stored_ok(opt.out_dir, run.run_id))) {
                if (mine) claims.release(run.run_id);
                release(job);
                {
                    std::lock_guard<std::mutex> lock(count_mutex);
                    ++summary.elsewhere;
                }
                progress.elsewhere();
                continue;
            }
            const auto t0 = Clock::now();
            ojson record = job.stored ? rescore_run(plan, run, *job.stored, exec, cache, &stages)
                                      : execute_run(plan, run, exec, cache, &stages);
            release(job);
            bool ok = record["status"] == "ok";
            std::string error = ok ? "" : record["error"].get<std::string>();
            try {
                write_record(opt.out_dir, record);
            } catch (const std::exception& e) {  // e.g. disk full: this run is lost, not the sweep
                ok = false;
                error = std::string("cannot store the record: ") + e.what();
                std::lock_guard<std::mutex> lock(count_mutex);
                if (summary.unstored++ == 0) summary.store_error = error;
            }
            claims.release(run.run_id);
            {
                std::lock_guard<std::mutex> lock(count_mutex);
                ok ? (job.stored ? ++summary.rescored : ++summary.ok) : ++summary.failed;
            }
            progress.report(run, ok, seconds_since(t0), error);
        }
    };
    const int jobs =
        std::max(1, std::min<int>(opt.jobs, static_cast<int>(std::max<size_t>(todo.size(), 1))));
    std::vector<std::thread> pool;
    for (int j = 1; j < jobs; ++j) pool.emplace_back(worker);
    worker();
    for (auto& t : pool) t.join();
    progress.finish();
    return summary;
}

}  // namespace pcb
