// Run claims: several `pcbench run` processes may share one results folder (shards, GNU
// parallel, a Slurm array, a second terminal), and each run is computed by one of them. Before
// running a run, a process creates DIR/claims/<run_id> with O_CREAT | O_EXCL (atomic on a local
// or NFSv3+ filesystem), holding its pid, host and start time, and removes it once the record is
// written. A claim that exists is another process's, and the run is left to it, unless the claim
// is stale: its process is gone (same host: no such pid), or it is older than `stale_after_s`
// (another host's process cannot be checked; default 48 h, a bound on one run's time), or it
// cannot be read (a half-written claim of a killed process older than a minute). A stale claim
// is taken over (removed, then claimed afresh). The folder is never locked as a whole.
#pragma once

#include <string>

namespace pcb {

struct ClaimHolder {
    long pid = 0;
    std::string host, start;
};

class RunClaims {
public:
    explicit RunClaims(const std::string& out_dir, double stale_after_s = 48 * 3600.0);
    /// True when this process now holds the claim of `run_id` (fresh, or a stale one taken over).
    bool try_claim(const std::string& run_id);
    /// Removes this process's claim of `run_id` (after its record was written or it failed).
    void release(const std::string& run_id);
    /// Who holds the claim of `run_id`, if anyone (for messages and tests).
    bool holder(const std::string& run_id, ClaimHolder& out) const;

private:
    bool stale(const std::string& path) const;
    std::string path_of(const std::string& run_id) const;
    std::string dir_;
    double stale_after_s_;
};

}  // namespace pcb
