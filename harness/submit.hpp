// Sweeps on a Slurm cluster (`pcbench submit`) and the collect step every sharded sweep ends with
// (`pcbench collect`). docs/cluster.md describes both for users.
//
// `submit MANIFEST --out DIR` writes two batch scripts under DIR/slurm/ and submits them with
// sbatch: a job array with one task per shard (`pcbench run MANIFEST --out DIR --shard I/N`, I =
// $SLURM_ARRAY_TASK_ID) and a collect job that depends on the array with afterany (it runs
// however the tasks end: failed, cancelled or timed out) and writes runs.csv, the tables, the
// claims, with a baseline compare.md, and the verdict DIR/verdict.json. N is fixed at the first
// submission and kept in DIR/slurm/submit.json with every submission's job ids; submitting again
// submits only the shards that still have a run without an ok record (missing, failed, timed out),
// as shards of the same N, once no job of an earlier submission is queued or running (checked with
// squeue), after removing the run claims those jobs left (DIR/claims: every claimant is gone).
//
// Everything here but the sbatch / squeue calls is plain logic, tested without a cluster.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "harness/manifest.hpp"
#include "harness/record.hpp"

namespace pcb {

struct SubmitOptions {
    std::string manifest, out;  // as given (made absolute by submit)
    std::string binary;         // the pcbench the tasks run; empty = this executable
    int tasks = 0;              // N; 0 = the stored N, else min(8, runs)
    int cpus_per_task = 1;      // --cpus-per-task; the task runs --jobs cpus/threads
    int threads = 1;            // --threads of each run
    std::string partition, time, mem, account;  // sbatch options, empty = the cluster's default
    std::vector<std::string> sbatch_args;       // more sbatch arguments, before the script
    std::string baseline;                       // collect compares against it when set
    bool dry_run = false, wait = false;
    double poll_s = 2.0;  // --wait: squeue poll interval
};

/// DIR/slurm/submit.json: the fixed shard count and what was submitted.
struct SubmitState {
    int tasks = 0;
    std::string manifest;  // absolute path of the first submission's manifest
    std::string baseline;  // the collect job's baseline ("" = none), kept for resubmissions
    std::vector<ojson> submissions;  // {array_job, collect_job, shards, runs, submitted_at}
};

std::string submit_state_path(const std::string& out_dir);
/// Reads DIR/slurm/submit.json; false when there is none. A malformed file is an error naming it.
bool read_submit_state(const std::string& out_dir, SubmitState& state);
void write_submit_state(const std::string& out_dir, const SubmitState& state);

/// The shards (ascending) of N that hold a run of `plan` with no ok record in `stored`.
std::vector<int> shards_to_run(const Plan& plan, const std::map<std::string, RunRecord>& stored,
                               int shard_count);
/// Slurm's --array list: ascending indices with runs of 3 or more as ranges ("0-3", "1,3,5-9").
std::string array_spec(const std::vector<int>& shards);

/// The sbatch scripts. `opt` holds absolute paths; `array_spec` and `shard_count` as above.
std::string shard_script(const SubmitOptions& opt, const std::string& experiment,
                         const std::string& array_spec, int shard_count);
std::string collect_script(const SubmitOptions& opt, const std::string& experiment);

/// `pcbench submit`: 0 when submitted (with --wait: the collect job's verdict, 0 = every run ok
/// and no regression, 1 otherwise); throws pcb::Error for what the user must fix (no sbatch, sbatch
/// refused, jobs of an earlier submission still queued, a different --tasks).
int submit(SubmitOptions opt);

/// The collect step: runs.csv, tables (md, csv, tex), claims and plot data as `pcbench report`,
/// with `baseline` a compare.md, then DIR/verdict.json (written last, atomically):
/// {verdict: ok | failed | incomplete | regressions, planned, ok, not_ok {status: n},
///  missing, regressions, shards_not_ok (of the stored N, when submitted), job (`job`: the
///  collect job passes its SLURM_JOB_ID; null when empty), written_at}. Without a baseline an
/// earlier compare.md is removed. Returns 0 for ok, else 1.
int collect_sweep(const std::string& out_dir, const std::string& baseline,
                  const std::string& job = "");

}  // namespace pcb
