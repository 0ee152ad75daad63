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
    std::vector<const Run*> todo;
    for (const auto& r : plan.runs) {
        if (shard_of(r.run_id, opt.shard_count) != opt.shard_index) continue;
        ++summary.in_shard;
        auto it = stored.find(r.run_id);
        if (opt.resume && it != stored.end() && it->second.value("status", "") == "ok") {
            ++summary.skipped;
            continue;
        }
        todo.push_back(&r);
    }
    DatasetCache cache(todo);
    StageCache stages;  // one GNG network per view for every later stage of the table, ...
    for (const Run* r : todo)
        for (const auto& k : stage_cache_keys(*r)) stages.expect(k);
    Progress progress(todo.size(), summary.skipped, opt.progress);
    std::atomic<size_t> next{0};
    std::mutex count_mutex;
    RunClaims claims(opt.out_dir);
    auto release = [&](const Run& run) {
        cache.release(run);
        for (const auto& k : stage_cache_keys(run)) stages.release(k);
    };
    auto worker = [&] {
        for (size_t i = next++; i < todo.size(); i = next++) {
            const Run& run = *todo[i];
            if (opt.stop && opt.stop->load()) {
                release(run);
                std::lock_guard<std::mutex> lock(count_mutex);
                ++summary.not_started;
                continue;
            }
            // Another process sharing the folder has it, or finished it since we looked.
            const bool mine = claims.try_claim(run.run_id);
            if (!mine || (opt.resume && stored_ok(opt.out_dir, run.run_id))) {
                if (mine) claims.release(run.run_id);
                release(run);
                {
                    std::lock_guard<std::mutex> lock(count_mutex);
                    ++summary.elsewhere;
                }
                progress.elsewhere();
                continue;
            }
            const auto t0 = Clock::now();
            ojson record = execute_run(plan, run, opt.threads, cache, &stages);
            release(run);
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
                ok ? ++summary.ok : ++summary.failed;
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
