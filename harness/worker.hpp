// Worker processes: `pcbench run` executes runs in child processes, so that a crash, a hang or a
// memory blow-up in any method (PCL, Open3D, CGAL, Torch, ours) costs one run, recorded as such,
// and the sweep goes on.
//
// - Spawned, never forked: posix_spawn of this very executable (/proc/self/exe, so a test binary's
//   own registered methods exist in its workers) with `--pcb-worker DIR THREADS KEEP DISK`, in its
//   own process group, core dumps off (RLIMIT_CORE 0), killed when the parent dies
//   (PR_SET_PDEATHSIG). A worker plans DIR/manifest.json itself (with DIR/origin.json, so the same
//   run ids) and runs what it is sent, one run at a time, keeping its dataset and stage caches
//   across runs.
// - Protocol: the parent writes one JSON line per message to the worker's stdin — a job
//   {"run_id", "rescore", "expect": [run ids]} or {"release": [run ids]} — and the worker answers
//   each job with one line on fd 3: the run's record, or {"error": "..."} when it could not run
//   it. stdout goes to the parent's stderr, so a library printing cannot break the protocol.
// - The parent (harness/runner.cpp) watches each busy worker: its exit (`crashed`, with the signal
//   or exit status), the run's wall time (`timeout`, past RunLimits::wall_s) and the resident
//   memory of the worker and every process under it, sampled every 50 ms (`out_of_memory`, past
//   RunLimits::memory_mb; RLIMIT_AS would break LibTorch's and Open3D's address-space reservations
//   and cgroups are not available to us). A worker past a limit is killed (SIGKILL, its group and
//   its descendants' groups) and replaced by a fresh one for the next run.
// - Stage cache: per worker in memory (the runs of one dataset item go to one worker, which is
//   told which runs to expect), and on disk between workers (StageCache::set_disk under
//   DIR/stage_cache/<host>-<pid>, removed at the end of the sweep): an output one worker computed
//   is read by the other instead of computed again.
#pragma once

#include <sys/types.h>

#include <string>
#include <vector>

namespace pcb {

/// The first argument that makes a process a worker.
inline constexpr const char* kWorkerFlag = "--pcb-worker";

/// Whether argv asks for a worker (argv[1] == kWorkerFlag).
bool is_worker_invocation(int argc, char** argv);
/// The worker's main loop; returns its exit status. Call from main() when
/// is_worker_invocation(): pcbench's and the test binary's mains do.
int worker_main(int argc, char** argv);

/// The parent's handle of one worker process.
class Worker {
public:
    /// Spawns `exe --pcb-worker args...`. Throws pcb::Error when it cannot be started.
    Worker(const std::string& exe, const std::vector<std::string>& args);
    ~Worker();  // kills the worker if it is still running, and reaps it
    Worker(const Worker&) = delete;
    Worker& operator=(const Worker&) = delete;

    pid_t pid() const { return pid_; }
    int result_fd() const { return result_fd_; }
    /// Writes one message line; false when the worker is gone (its stdin closed).
    bool send(const std::string& line);
    /// Reads what is available on fd 3 into complete lines; sets `eof` when the worker closed it
    /// (it exited or died).
    std::vector<std::string> read_lines(bool& eof);
    /// Resident memory of the worker and every process under it, in bytes (0 once gone).
    size_t resident_bytes() const;
    /// SIGKILL to the worker's process group and to each descendant's group.
    void kill_all();
    /// Closes its stdin (the worker ends after its current run) and reaps it; returns the wait
    /// status (waitpid's), or -1 when already reaped.
    int finish();
    /// Reaps a worker that closed fd 3; returns the wait status.
    int reap();

private:
    pid_t pid_ = -1;
    int to_fd_ = -1, result_fd_ = -1;
    std::string buffer_;
    bool reaped_ = false;
    int status_ = -1;
};

/// "signal 11 (SIGSEGV)", "exit status 3": how a worker ended, from a wait status.
std::string describe_wait_status(int status);

/// The running executable (/proc/self/exe resolved).
std::string self_executable();

}  // namespace pcb
