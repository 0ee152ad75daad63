#include "harness/runner.hpp"

#include <atomic>
#include <chrono>
#include <future>
#include <mutex>
#include <thread>

#include "core/error.hpp"
#include "core/hash.hpp"
#include "harness/progress.hpp"
#include "harness/provenance.hpp"
#include "harness/store.hpp"
#include "metrics/cache.hpp"

namespace pcb {

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
    return std::chrono::duration<double>(Clock::now() - t0).count();
}

// Dataset items are built once per process and shared by every run that uses them; an item is
// dropped when no run of this process needs it any more.
class DatasetCache {
public:
    explicit DatasetCache(const std::vector<const Run*>& runs) {
        for (const Run* r : runs) ++uses_[key(*r)];
    }
    std::shared_ptr<const DatasetItem> get(const Run& r) {
        std::shared_future<std::shared_ptr<const DatasetItem>> f;
        std::promise<std::shared_ptr<const DatasetItem>> p;
        bool build = false;
        {
            std::lock_guard<std::mutex> lock(mutex_);
            auto it = items_.find(key(r));
            if (it == items_.end()) {
                f = p.get_future().share();
                items_.emplace(key(r), f);
                build = true;
            } else {
                f = it->second;
            }
        }
        if (build) {
            try {
                p.set_value(std::make_shared<const DatasetItem>(
                    r.dataset.info->make(r.dataset.params, r.dataset.item, r.data_seed)));
            } catch (...) {
                p.set_exception(std::current_exception());
            }
        }
        return f.get();
    }
    void release(const Run& r) {
        std::lock_guard<std::mutex> lock(mutex_);
        if (--uses_[key(r)] == 0) items_.erase(key(r));
    }

private:
    static std::string key(const Run& r) {
        return r.dataset.key + "#" + std::to_string(r.data_seed);
    }
    std::mutex mutex_;
    std::map<std::string, size_t> uses_;
    std::map<std::string, std::shared_future<std::shared_ptr<const DatasetItem>>> items_;
};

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
    return r;
}

void run_stages_and_metrics(const Plan& plan, const Run& run, const DatasetItem& item, int threads,
                            ojson& record) {
    MetricInput in;
    in.input = &item.input;
    in.gt = &item.gt;
    in.mesh = item.mesh.get();
    in.seed = run.seed;
    in.threads = threads;
    in.cache = make_metric_cache();
    std::map<std::string, std::map<std::string, double>> pool_stats;
    in.pool_stats = &pool_stats;
    record["counts"]["points_in"] = item.input.size();
    Cloud current = item.input;
    for (const auto& s : run.stages) {
        if (!s.info->make_cloud_stage)
            throw Error("stage '" + s.stage + "': method '" + s.method + "' is a " +
                        to_string(s.info->kind) + ", which this runner cannot chain yet");
        auto stage = s.info->make_cloud_stage(s.params);
        Context ctx{derive_seed(run.seed, s.stage), threads};
        const auto t0 = Clock::now();
        try {
            current = stage->apply(current, ctx);
        } catch (const std::exception& e) {
            throw Error("stage '" + s.stage + "' (" + s.method + "): " + e.what());
        }
        in.stage_time_s[s.stage] = seconds_since(t0);
        record["timings_s"][s.stage] = in.stage_time_s[s.stage];
        record["counts"]["points." + s.stage] = current.size();
        current.check("stage '" + s.stage + "' (" + s.method + ") output");
    }
    record["counts"]["points_out"] = current.size();
    in.pred = &current;
    const auto t0 = Clock::now();
    for (const auto& m : plan.metrics) {
        try {
            for (const auto& [name, value] : m.info->compute(in, m.params))
                record["metrics"][name] = value;
        } catch (const std::exception& e) {
            throw Error("metric '" + m.name + "': " + e.what());
        }
    }
    record["timings_s"]["metrics"] = seconds_since(t0);
    record["pool_stats"] = ojson::object();
    for (const auto& [value, stats] : pool_stats)
        for (const auto& [k, v] : stats) record["pool_stats"][value][k] = v;
}

}  // namespace

int shard_of(const std::string& run_id, int shard_count) {
    return static_cast<int>(std::stoull(run_id.substr(0, 8), nullptr, 16) %
                            static_cast<uint64_t>(shard_count));
}

namespace {
ojson execute_with(const Plan& plan, const Run& run, int threads, DatasetCache* cache) {
    const std::string start = utc_now_iso();
    ojson record = base_record(plan, run);
    try {
        const auto t0 = Clock::now();
        std::shared_ptr<const DatasetItem> item =
            cache ? cache->get(run)
                  : std::make_shared<const DatasetItem>(run.dataset.info->make(
                        run.dataset.params, run.dataset.item, run.data_seed));
        record["timings_s"]["dataset"] = seconds_since(t0);
        run_stages_and_metrics(plan, run, *item, threads, record);
    } catch (const std::exception& e) {
        record["status"] = "failed";
        record["error"] = e.what();
    }
    record["provenance"] = provenance(threads, run.seed, start, utc_now_iso());
    return record;
}
}  // namespace

ojson execute_run(const Plan& plan, const Run& run, int threads) {
    return execute_with(plan, run, threads, nullptr);
}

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
    Progress progress(todo.size(), summary.skipped, opt.progress);
    std::atomic<size_t> next{0};
    std::mutex count_mutex;
    auto worker = [&] {
        for (size_t i = next++; i < todo.size(); i = next++) {
            const Run& run = *todo[i];
            const auto t0 = Clock::now();
            ojson record = execute_with(plan, run, opt.threads, &cache);
            cache.release(run);
            bool ok = record["status"] == "ok";
            std::string error = ok ? "" : record["error"].get<std::string>();
            try {
                write_record(opt.out_dir, record);
            } catch (const std::exception& e) {  // e.g. disk full: this run is lost, not the sweep
                ok = false;
                error = std::string("cannot store the record: ") + e.what();
            }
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
