// Runner: a thread pool over the runs of a plan (or of one shard of it: identity.hpp shard_of).
// Each run is isolated (an exception becomes a `failed` record and the sweep goes on:
// harness/execute.hpp), each record is written atomically, and runs stored as ok are skipped on
// resume — unless the plan has metrics they were not scored with (a metric added to the
// manifest): then only those are computed (execute.hpp rescore_run) and merged into the record.
// Several processes may share one folder: each run is claimed first (harness/claims.hpp) and left
// to the process that holds it. Seeds come from the plan, never from the order of execution.
#pragma once

#include <atomic>
#include <map>
#include <string>
#include <vector>

#include "harness/manifest.hpp"

namespace pcb {

struct RunOptions {
    std::string out_dir;  // results folder (DIR/runs/<run_id>.json)
    int jobs = 1;         // runs in parallel
    int threads = 1;      // Context::threads of each run's stages and metrics
    int shard_index = 0;  // this process runs the runs whose id falls in shard I of N
    int shard_count = 1;
    bool resume = true;  // skip run ids already stored with status ok (scoring what they lack)
    /// Keep each run's stage outputs under DIR/outputs (harness/outputs.hpp), so a metric added
    /// later is computed from them.
    bool keep_outputs = false;
    /// `pcbench rescore`: only compute the metrics that stored ok runs lack; run nothing new.
    bool rescore_only = false;
    /// Run each run in a worker process (harness/worker.hpp): a crash, hang or memory blow-up is
    /// that run's status (crashed, timeout, out_of_memory) and the sweep goes on. The CLI's
    /// default; off = threads of this process (`--in-process`), the same records.
    bool isolate = false;
    std::string worker_exe;  // the worker executable; empty = this one (/proc/self/exe)
    bool progress = true;    // progress on stderr (a live line on a terminal, plain lines else)
    /// When set and it becomes true (SIGINT/SIGTERM), no further run starts; the runs in flight
    /// finish and are stored, so a rerun completes the sweep.
    const std::atomic<bool>* stop = nullptr;
};

struct RunSummary {
    size_t planned = 0;    // runs in the plan
    size_t in_shard = 0;   // runs of this shard
    size_t skipped = 0;    // already stored as ok with every metric of the plan
    size_t rescored = 0;   // stored as ok, the metrics they lacked computed now
    size_t unrun = 0;      // rescore_only: no stored ok record (left to `pcbench run`)
    size_t elsewhere = 0;  // claimed by another process sharing the folder (harness/claims.hpp)
    size_t ok = 0, failed = 0;
    size_t not_started = 0;   // left when `stop` was raised
    size_t interrupted = 0;   // failed while stopping (the signal reached them too): unrecorded
    size_t unstored = 0;      // computed, but their record could not be written (disk full, ...)
    std::string store_error;  // the first such error
    std::map<std::string, size_t> by_status;  // runs not ok, by status (failed, crashed, ...)
    struct Problem {
        std::string run_id, label, status, error;
    };
    std::vector<Problem> problems;  // the first 20 of them
};

RunSummary run_plan(const Plan& plan, const RunOptions& options);

}  // namespace pcb
