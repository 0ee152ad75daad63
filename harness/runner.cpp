#include "harness/runner.hpp"

#include <atomic>
#include <chrono>
#include <future>
#include <mutex>
#include <thread>

#include "core/error.hpp"
#include "core/process.hpp"
#include "harness/pipeline.hpp"
#include "harness/progress.hpp"
#include "harness/provenance.hpp"
#include "harness/stage_cache.hpp"
#include "harness/store.hpp"

namespace pcb {

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
    return std::chrono::duration<double>(Clock::now() - t0).count();
}

DatasetItem make_view(const Run& r, const std::string& item, uint64_t seed) {
    return r.dataset.info->make(r.dataset.params, item, seed);
}

// A pair of two views of a sequence: A is the target, B the source, T_ab = T_world_A⁻¹ T_world_B.
DatasetItem make_pair(const Run& r, const DatasetItem& a, const DatasetItem& b) {
    for (const DatasetItem* v : {&a, &b})
        if (!v->pose)
            throw Error("dataset generator '" + r.dataset.generator + "': item '" + v->id +
                        "' has no pose, so it cannot be paired");
    DatasetItem pair;
    pair.id = r.dataset.item;
    pair.input = a.input;
    pair.gt = a.gt;
    pair.mesh = a.mesh;
    pair.pose = a.pose;
    pair.input_b = std::make_shared<const Cloud>(b.input);
    pair.T_ab = a.pose->inverse() * *b.pose;
    return pair;
}

// Dataset items (single views) are built once per process and shared by every run that uses
// them, pairs of views included; an item is dropped when no run of this process needs it any
// more.
class DatasetCache {
public:
    explicit DatasetCache(const std::vector<const Run*>& runs) {
        for (const Run* r : runs)
            for (const auto& k : keys(*r)) ++uses_[k];
    }
    std::shared_ptr<const DatasetItem> get(const Run& r) {
        if (!r.dataset.is_view_pair())
            return get(key(r.dataset.key, r.data_seed),
                       [&] { return make_view(r, r.dataset.item, r.data_seed); });
        const auto a = get(key(r.dataset.key_a, r.data_seed),
                           [&] { return make_view(r, r.dataset.view_a, r.data_seed); });
        const auto b = get(key(r.dataset.key_b, r.data_seed_b),
                           [&] { return make_view(r, r.dataset.view_b, r.data_seed_b); });
        return std::make_shared<const DatasetItem>(make_pair(r, *a, *b));
    }
    void release(const Run& r) {
        std::lock_guard<std::mutex> lock(mutex_);
        for (const auto& k : keys(r))
            if (--uses_[k] == 0) items_.erase(k);
    }

private:
    using Item = std::shared_ptr<const DatasetItem>;
    static std::string key(const std::string& k, uint64_t seed) {
        return k + "#" + std::to_string(seed);
    }
    static std::vector<std::string> keys(const Run& r) {
        if (!r.dataset.is_view_pair()) return {key(r.dataset.key, r.data_seed)};
        return {key(r.dataset.key_a, r.data_seed), key(r.dataset.key_b, r.data_seed_b)};
    }
    template <class Make>
    Item get(const std::string& k, Make make) {
        std::shared_future<Item> f;
        std::promise<Item> p;
        bool build = false;
        {
            std::lock_guard<std::mutex> lock(mutex_);
            auto it = items_.find(k);
            if (it == items_.end()) {
                f = p.get_future().share();
                items_.emplace(k, f);
                build = true;
            } else {
                f = it->second;
            }
        }
        if (build) {
            try {
                p.set_value(std::make_shared<const DatasetItem>(make()));
            } catch (...) {
                p.set_exception(std::current_exception());
            }
        }
        return f.get();
    }
    std::mutex mutex_;
    std::map<std::string, size_t> uses_;
    std::map<std::string, std::shared_future<Item>> items_;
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
    if (run.dataset.is_view_pair()) r["data_seed_b"] = run.data_seed_b;
    return r;
}

}  // namespace

int shard_of(const std::string& run_id, int shard_count) {
    return static_cast<int>(std::stoull(run_id.substr(0, 8), nullptr, 16) %
                            static_cast<uint64_t>(shard_count));
}

namespace {
ojson execute_with(const Plan& plan, const Run& run, int threads, DatasetCache& cache,
                   StageCache* stages = nullptr) {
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
}  // namespace

ojson execute_run(const Plan& plan, const Run& run, int threads) {
    DatasetCache cache({&run});
    return execute_with(plan, run, threads, cache);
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
    StageCache stages;  // one GNG network per view for every later stage of the table, ...
    for (const Run* r : todo)
        for (const auto& k : stage_cache_keys(*r)) stages.expect(k);
    Progress progress(todo.size(), summary.skipped, opt.progress);
    std::atomic<size_t> next{0};
    std::mutex count_mutex;
    auto worker = [&] {
        for (size_t i = next++; i < todo.size(); i = next++) {
            const Run& run = *todo[i];
            const auto t0 = Clock::now();
            ojson record = execute_with(plan, run, opt.threads, cache, &stages);
            cache.release(run);
            for (const auto& k : stage_cache_keys(run)) stages.release(k);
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
