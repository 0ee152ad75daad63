#include "harness/runner.hpp"

#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <thread>

#include "core/error.hpp"
#include "core/stopwatch.hpp"
#include "harness/claims.hpp"
#include "harness/dataset_cache.hpp"
#include "harness/execute.hpp"
#include "harness/identity.hpp"
#include "harness/labels.hpp"
#include "harness/pipeline.hpp"
#include "harness/progress.hpp"
#include "harness/provenance.hpp"
#include "harness/stage_cache.hpp"
#include "harness/store.hpp"
#include "harness/worker.hpp"

namespace pcb {

namespace fs = std::filesystem;

namespace {

struct Job {
    const Run* run;
    const RunRecord* stored;  // rescore: the stored ok record that lacks metrics
};

// What both ways of running share: the claim before a job, the store and the counts after it.
class Sweep {
public:
    Sweep(const Plan& plan, const RunOptions& opt, RunSummary& summary, size_t todo)
        : plan_(plan),
          opt_(opt),
          summary_(summary),
          claims_(opt.out_dir),
          progress_(todo, summary.skipped, opt.progress) {}

    bool stopping() const { return opt_.stop && opt_.stop->load(); }

    // Whether this process may run `job` now; counts it as not started or elsewhere when not.
    bool begin(const Job& job) {
        if (stopping()) {
            std::lock_guard<std::mutex> lock(mutex_);
            ++summary_.not_started;
            return false;
        }
        // Another process sharing the folder has it, or finished it since we looked.
        const bool mine = claims_.try_claim(job.run->run_id);
        if (!mine || (opt_.resume && !job.stored && stored_ok(opt_.out_dir, job.run->run_id))) {
            if (mine) claims_.release(job.run->run_id);
            {
                std::lock_guard<std::mutex> lock(mutex_);
                ++summary_.elsewhere;
            }
            progress_.elsewhere();
            return false;
        }
        return true;
    }

    // Stores the record of a begun job and releases its claim.
    void end(const Job& job, const RunRecord& record, double seconds) {
        const Run& run = *job.run;
        bool ok = record.ok();
        std::string error = ok ? "" : record.error.value_or("");
        if (!ok && opt_.stop && opt_.stop->load()) {
            // A run that fails while the sweep stops on a signal was most likely stopped by it
            // too (a batch system's scancel signals every process of the job: the programs a
            // run started, its worker): not a result. It stays unrecorded and runs again.
            claims_.release(run.run_id);
            std::lock_guard<std::mutex> lock(mutex_);
            ++summary_.interrupted;
            return;
        }
        try {
            write_record(opt_.out_dir, record);
        } catch (const std::exception& e) {  // e.g. disk full: this run is lost, not the sweep
            ok = false;
            error = std::string("cannot store the record: ") + e.what();
            std::lock_guard<std::mutex> lock(mutex_);
            if (summary_.unstored++ == 0) summary_.store_error = error;
        }
        claims_.release(run.run_id);
        {
            std::lock_guard<std::mutex> lock(mutex_);
            ok ? (job.stored ? ++summary_.rescored : ++summary_.ok) : ++summary_.failed;
            const std::string& status = record.status;
            if (!ok) {
                ++summary_.by_status[status];
                if (summary_.problems.size() < 20)
                    summary_.problems.push_back(
                        {run.run_id, run_label(record.axes), status, error});
            }
        }
        progress_.report(run, ok, seconds, error);
    }

    void finish() { progress_.finish(); }

private:
    const Plan& plan_;
    const RunOptions& opt_;
    RunSummary& summary_;
    RunClaims claims_;
    Progress progress_;
    std::mutex mutex_;
};

ExecOptions exec_options(const RunOptions& opt) {
    ExecOptions exec;
    exec.threads = opt.threads;
    exec.out_dir = opt.out_dir;
    exec.keep_outputs = opt.keep_outputs;
    return exec;
}

// In-process: a thread pool over the jobs, one dataset and stage cache for all of them.
void run_in_process(const Plan& plan, const RunOptions& opt, const std::vector<Job>& jobs,
                    Sweep& sweep) {
    std::vector<const Run*> todo;
    for (const auto& j : jobs) todo.push_back(j.run);
    DatasetCache cache(todo);
    StageCache stages;  // one GNG network per view for every later stage of the table, ...
    for (const Run* r : todo)
        for (const auto& k : stage_cache_keys(*r)) stages.expect(k);
    auto release = [&](const Run& run) {
        cache.release(run);
        for (const auto& k : stage_cache_keys(run)) stages.release(k);
    };
    const ExecOptions exec = exec_options(opt);
    std::atomic<size_t> next{0};
    auto worker = [&] {
        for (size_t i = next++; i < jobs.size(); i = next++) {
            const Job& job = jobs[i];
            if (!sweep.begin(job)) {
                release(*job.run);
                continue;
            }
            const auto t0 = Clock::now();
            RunRecord record = job.stored
                                   ? rescore_run(plan, *job.run, *job.stored, exec, cache, &stages)
                                   : execute_run(plan, *job.run, exec, cache, &stages);
            release(*job.run);
            sweep.end(job, record, seconds_since(t0));
        }
    };
    const int n =
        std::max(1, std::min<int>(opt.jobs, static_cast<int>(std::max<size_t>(jobs.size(), 1))));
    std::vector<std::thread> pool;
    for (int j = 1; j < n; ++j) pool.emplace_back(worker);
    worker();
    for (auto& t : pool) t.join();
}

// Isolated: worker processes (harness/worker.hpp), the runs of one dataset item to one worker
// (its in-memory stage cache serves them), idle workers taking whole groups in plan order and, at
// the end, single runs from the largest group left (the disk tier spares their stages).
class IsolatedPool {
public:
    IsolatedPool(const Plan& plan, const RunOptions& opt, const std::vector<Job>& jobs,
                 Sweep& sweep)
        : plan_(plan), opt_(opt), jobs_(jobs), sweep_(sweep) {
        std::map<std::string, size_t> group_of;
        for (size_t i = 0; i < jobs.size(); ++i) {
            auto [it, fresh] = group_of.emplace(jobs[i].run->dataset.key, groups_.size());
            if (fresh) groups_.emplace_back();
            groups_[it->second].push_back(i);
        }
        exe_ = opt.worker_exe.empty() ? self_executable() : opt.worker_exe;
        disk_ =
            (fs::path(opt.out_dir) / "stage_cache" / (host_name() + "-" + std::to_string(getpid())))
                .string();
        std::error_code ec;
        fs::remove_all(disk_, ec);  // left by a killed sweep whose process id this one reuses
        ec.clear();
        fs::create_directories(disk_, ec);
        if (ec) disk_.clear();  // no disk tier: each worker computes for itself
        slots_.resize(static_cast<size_t>(std::max(1, opt.jobs)));
    }

    ~IsolatedPool() {
        for (auto& s : slots_)
            if (s.worker) s.worker->finish();
        std::error_code ec;
        if (!disk_.empty()) fs::remove_all(disk_, ec);
        fs::remove(fs::path(opt_.out_dir) / "stage_cache", ec);  // when empty
    }

    void run() {
        while (true) {
            for (size_t s = 0; s < slots_.size(); ++s)
                if (!slots_[s].job) dispatch(s);
            std::vector<pollfd> fds;
            std::vector<size_t> who;
            for (size_t s = 0; s < slots_.size(); ++s)
                if (slots_[s].job) {
                    fds.push_back({slots_[s].worker->result_fd(), POLLIN, 0});
                    who.push_back(s);
                }
            if (fds.empty()) break;  // nothing in flight and nothing more to start
            const int n = poll(fds.data(), fds.size(), 50);
            for (size_t k = 0; n > 0 && k < fds.size(); ++k)
                if (fds[k].revents & (POLLIN | POLLHUP | POLLERR)) collect(who[k]);
            for (size_t s : who) watch(s);
        }
    }

private:
    struct Slot {
        std::unique_ptr<Worker> worker;
        std::optional<size_t> job;  // index into jobs_
        Clock::time_point start;
        std::string start_iso;
        size_t group = SIZE_MAX;  // the group it works through
        bool announced = false;   // its worker has been told the group's runs
        size_t peak_bytes = 0;
    };

    // The next job for slot s: its group's next, else a fresh group's first, else one taken from
    // the end of the largest group left (told to its owner as released).
    std::optional<size_t> next_job(size_t s) {
        Slot& slot = slots_[s];
        if (slot.group != SIZE_MAX && next_in_group_[slot.group] < groups_[slot.group].size())
            return groups_[slot.group][next_in_group_[slot.group]++];
        if (next_group_ < groups_.size()) {
            slot.group = next_group_++;
            slot.announced = false;
            next_in_group_.resize(groups_.size(), 0);
            return groups_[slot.group][next_in_group_[slot.group]++];
        }
        next_in_group_.resize(groups_.size(), 0);
        size_t best = SIZE_MAX, left = 0;
        for (size_t g = 0; g < groups_.size(); ++g) {
            const size_t l = groups_[g].size() - next_in_group_[g];
            if (l > left) best = g, left = l;
        }
        if (best == SIZE_MAX) return std::nullopt;
        const size_t j = groups_[best].back();
        groups_[best].pop_back();
        for (auto& other : slots_)
            if (other.group == best && other.worker)
                other.worker->send(ojson{{"release", {jobs_[j].run->run_id}}}.dump());
        slot.group = SIZE_MAX;
        return j;
    }

    void dispatch(size_t s) {
        Slot& slot = slots_[s];
        while (true) {
            const auto j = next_job(s);
            if (!j) return;
            const Job& job = jobs_[*j];
            const bool in_group = slot.group != SIZE_MAX;
            if (!sweep_.begin(job)) {
                if (in_group && slot.announced && slot.worker)
                    slot.worker->send(ojson{{"release", {job.run->run_id}}}.dump());
                if (!sweep_.stopping()) continue;
                // Stopping: every job left counts as not started.
                while (auto rest = next_job(s)) sweep_.begin(jobs_[*rest]);
                return;
            }
            for (int attempt = 0; attempt < 2 && !slot.job; ++attempt) {
                if (!slot.worker) {
                    try {
                        slot.worker = std::make_unique<Worker>(
                            exe_,
                            std::vector<std::string>{opt_.out_dir, std::to_string(opt_.threads),
                                                     opt_.keep_outputs ? "1" : "0", disk_});
                    } catch (const std::exception& e) {
                        sweep_.end(job,
                                   failure_record(plan_, *job.run, status::crashed, e.what(),
                                                  opt_.threads, utc_now_iso()),
                                   0.0);
                        return;
                    }
                    slot.announced = false;  // a fresh worker knows nothing of its group
                }
                ojson msg = {{"run_id", job.run->run_id}, {"rescore", job.stored != nullptr}};
                if (in_group && !slot.announced) {
                    // This run and the rest of its group: the worker keeps what they share.
                    msg["expect"] = ojson::array();
                    const auto& g = groups_[slot.group];
                    for (size_t k = next_in_group_[slot.group] - 1; k < g.size(); ++k)
                        msg["expect"].push_back(jobs_[g[k]].run->run_id);
                }
                if (slot.worker->send(msg.dump())) {
                    slot.announced = slot.announced || in_group;
                    slot.job = *j;
                    break;
                }
                slot.worker->kill_all();  // it died between runs: a fresh one
                slot.worker->reap();
                slot.worker.reset();
            }
            if (!slot.job) {
                sweep_.end(job,
                           failure_record(plan_, *job.run, status::crashed,
                                          "two fresh worker processes ended before taking the run",
                                          opt_.threads, utc_now_iso()),
                           0.0);
                return;
            }
            slot.start = Clock::now();
            slot.start_iso = utc_now_iso();
            slot.peak_bytes = 0;
            return;
        }
    }

    // Reads slot s's answer, or its death.
    void collect(size_t s) {
        Slot& slot = slots_[s];
        bool eof = false;
        for (const auto& line : slot.worker->read_lines(eof)) {
            if (!slot.job) continue;
            const Job& job = jobs_[*slot.job];
            RunRecord record;
            try {
                const ojson answer = ojson::parse(line);
                if (answer.contains("run_id"))
                    record = record_from_json(answer, "the worker's answer");
                else
                    record = failure_record(plan_, *job.run, status::failed,
                                            answer.value("error", std::string("no record")),
                                            opt_.threads, slot.start_iso);
            } catch (const std::exception& e) {
                record =
                    failure_record(plan_, *job.run, status::failed,
                                   std::string("unreadable answer from the worker: ") + e.what(),
                                   opt_.threads, slot.start_iso);
            }
            finish_job(s, record);
        }
        if (!eof) return;
        const int status = slot.worker->reap();
        if (slot.job) {
            const Job& job = jobs_[*slot.job];
            finish_job(s,
                       failure_record(plan_, *job.run, status::crashed,
                                      "the run's worker process died from " +
                                          describe_wait_status(status) +
                                          " (core dumps are off in workers; rerun it with "
                                          "`pcbench run --in-process` under a debugger)",
                                      opt_.threads, slot.start_iso),
                       status);
        }
        slot.worker.reset();
    }

    // Kills slot s's worker when its run passed a limit.
    void watch(size_t s) {
        Slot& slot = slots_[s];
        if (!slot.job || !slot.worker) return;
        const Run& run = *jobs_[*slot.job].run;
        const double elapsed = seconds_since(slot.start);
        const size_t bytes = run.limits.memory_mb > 0 ? slot.worker->resident_bytes() : 0;
        slot.peak_bytes = std::max(slot.peak_bytes, bytes);
        std::string status, error;
        if (run.limits.wall_s > 0 && elapsed > run.limits.wall_s) {
            status = status::timeout;
            error = "the run passed its wall-time limit of " +
                    format_value(ojson(run.limits.wall_s)) +
                    " s (limits.wall_s) and its worker process was killed";
        } else if (run.limits.memory_mb > 0 && bytes > run.limits.memory_mb * 1048576.0) {
            status = status::out_of_memory;
            error = "the run's resident memory reached " + std::to_string(bytes >> 20) +
                    " MiB, past its limit of " + format_value(ojson(run.limits.memory_mb)) +
                    " MiB (limits.memory_mb), and its worker process was killed";
        }
        if (status.empty()) return;
        slot.worker->kill_all();
        slot.worker->reap();
        slot.worker.reset();
        finish_job(s, failure_record(plan_, run, status, error, opt_.threads, slot.start_iso));
    }

    void finish_job(size_t s, RunRecord record, std::optional<int> wait_status = std::nullopt) {
        Slot& slot = slots_[s];
        const Job& job = jobs_[*slot.job];
        if (wait_status) {
            record.worker =
                worker_info(describe_wait_status(*wait_status),
                            WIFSIGNALED(*wait_status) ? std::optional<int>(WTERMSIG(*wait_status))
                                                      : std::nullopt,
                            WIFEXITED(*wait_status) ? std::optional<int>(WEXITSTATUS(*wait_status))
                                                    : std::nullopt);
        }
        if (!record.ok() && slot.peak_bytes > 0)
            set_peak_resident_mb(record, static_cast<double>(slot.peak_bytes) / 1048576.0);
        const double seconds = seconds_since(slot.start);
        slot.job.reset();
        sweep_.end(job, record, seconds);
    }

    const Plan& plan_;
    const RunOptions& opt_;
    const std::vector<Job>& jobs_;
    Sweep& sweep_;
    std::vector<std::vector<size_t>> groups_;  // job indices by dataset item, in plan order
    std::vector<size_t> next_in_group_;
    size_t next_group_ = 0;
    std::vector<Slot> slots_;
    std::string exe_, disk_;
};

}  // namespace

RunSummary run_plan(const Plan& plan, const RunOptions& opt) {
    if (opt.shard_count < 1 || opt.shard_index < 0 || opt.shard_index >= opt.shard_count)
        throw Error("--shard " + std::to_string(opt.shard_index) + "/" +
                    std::to_string(opt.shard_count) + ": expected I/N with 0 <= I < N");
    RunSummary summary;
    summary.planned = plan.runs.size();
    save_manifest(opt.out_dir, plan);
    // A shard reads only its own runs' records: with N shards of a large sweep sharing a folder,
    // every shard reading every record would cost N times the store (the collect step reads
    // them all once, and removes the temporary files killed writers left).
    std::map<std::string, RunRecord> stored;
    if (opt.shard_count > 1) {
        std::vector<std::string> mine;
        for (const auto& r : plan.runs)
            if (shard_of(r.run_id, opt.shard_count) == opt.shard_index) mine.push_back(r.run_id);
        stored = load_records_of(opt.out_dir, mine);
    } else {
        stored = load_records(opt.out_dir, true);
    }
    std::vector<Job> jobs;
    for (const auto& r : plan.runs) {
        if (shard_of(r.run_id, opt.shard_count) != opt.shard_index) continue;
        ++summary.in_shard;
        auto it = stored.find(r.run_id);
        const bool ok = it != stored.end() && it->second.ok();
        if ((opt.resume || opt.rescore_only) && ok) {
            if (missing_metrics(plan, r, it->second).empty()) {
                ++summary.skipped;
                continue;
            }
            jobs.push_back({&r, &it->second});
            continue;
        }
        if (opt.rescore_only) {
            ++summary.unrun;
            continue;
        }
        jobs.push_back({&r, nullptr});
    }
    Sweep sweep(plan, opt, summary, jobs.size());
    if (opt.isolate && !jobs.empty()) {
        // A worker that dies while we write to it must not take this process with it.
        struct sigaction ignore {
        }, old{};
        ignore.sa_handler = SIG_IGN;
        sigaction(SIGPIPE, &ignore, &old);
        {
            IsolatedPool pool(plan, opt, jobs, sweep);
            pool.run();
        }
        sigaction(SIGPIPE, &old, nullptr);
    } else {
        run_in_process(plan, opt, jobs, sweep);
    }
    sweep.finish();
    return summary;
}

}  // namespace pcb
