// Running an external program (PCL-free): `/bin/sh -c COMMAND` started with posix_spawn (the
// harness is multithreaded: no hand-written fork + exec), in its own process group
// (POSIX_SPAWN_SETPGROUP), stdin from /dev/null, stdout and stderr to files, signal mask and the
// usual termination signals reset to their defaults, descriptors above 2 closed in the child
// (glibc >= 2.34). The command runs in pcbench's working directory with pcbench's environment.
//
// Waiting polls waitid(WNOHANG | WNOWAIT) with short sleeps (1 ms growing to 20 ms). When the
// shell ends, or when `timeout_s` passes, every process still in its group is killed (SIGKILL
// to -pgid) while the shell is still a zombie (so the group id cannot be reused yet), then the
// shell is reaped. A program that leaves the group on purpose (setsid, setpgid) is not tracked.
//
// A failure (non-zero exit, a signal, a timeout, or a caller's check on what the program wrote)
// is a ProcessError: a pcb::Error that carries the command, the exit status or signal, the
// timed-out flag and the last ~4000 characters of stdout and stderr, so the runner can keep them
// in the run's record (record["process"]; a timeout gets status "timeout").
#pragma once

#include <string>

#include "core/error.hpp"

namespace pcb {

/// What a finished (or killed) command did.
struct ProcessResult {
    std::string command;
    int exit_status = -1;    // 0..255 when the shell exited, else -1
    int signal = 0;          // the signal that ended it (SIGKILL after a timeout), else 0
    bool timed_out = false;  // killed because timeout_s passed
    double timeout_s = 0;    // the limit it ran under (0 = none)
    double seconds = 0;      // wall time from start to reaping
    std::string stdout_text, stderr_text;  // the last kOutputKept characters of each
    bool ok() const { return exit_status == 0 && signal == 0 && !timed_out; }
    static constexpr size_t kOutputKept = 64 * 1024;
};

/// "exited with status 3 after 0.12 s", "was killed by signal 11 (Segmentation fault) after
/// 0.2 s", "timed out after 2 s (timeout_s) and was killed", or "exited with status 0 after 1 s".
std::string describe(const ProcessResult& r);

/// A failed external command. what() = "<who>: command <describe()>[; <detail>]; last stderr
/// line: <line>" (or the message given).
class ProcessError : public Error {
public:
    static constexpr size_t kTail = 4000;  // characters of stdout / stderr kept

    /// A command that failed by itself (exit status, signal, timeout); `who` names the caller.
    ProcessError(const std::string& who, const ProcessResult& r);
    /// A command that exited 0 but whose output was unusable: `message` says why (e.g. the
    /// reader's "<file>: line 3: expected a number, found 'x'"); the output is kept all the same.
    static ProcessError bad_output(const std::string& message, const ProcessResult& r);

    /// The same error with `prefix` in front of the message (the pipeline names the stage).
    ProcessError with_prefix(const std::string& prefix) const;

    const std::string& command() const { return command_; }
    int exit_status() const { return exit_status_; }
    int signal() const { return signal_; }
    bool timed_out() const { return timed_out_; }
    const std::string& stdout_tail() const { return stdout_; }
    const std::string& stderr_tail() const { return stderr_; }

private:
    struct Raw {};
    ProcessError(Raw, const std::string& what, const ProcessResult& r);
    ProcessError(const std::string& what, const ProcessError& from);
    std::string command_, stdout_, stderr_;
    int exit_status_ = -1, signal_ = 0;
    bool timed_out_ = false;
};

/// The last `n` characters of `s` (all of it when shorter).
std::string tail(const std::string& s, size_t n);
/// The last non-empty line of `s`, without its newline ("" when none).
std::string last_line(const std::string& s);
/// `s` with every byte that is not part of valid UTF-8 replaced by U+FFFD (records are JSON).
std::string valid_utf8(const std::string& s);
/// `s` as one POSIX shell word: wrapped in single quotes, each ' written as '\''.
std::string shell_quote(const std::string& s);

/// Runs `/bin/sh -c command` as described above, with stdout to `stdout_path` and stderr to
/// `stderr_path` (created or truncated). timeout_s <= 0: no limit. Returns when it is over;
/// never throws for what the command did (see ProcessResult::ok), only when it cannot be
/// started (pcb::Error).
ProcessResult run_shell(const std::string& command, double timeout_s,
                        const std::string& stdout_path, const std::string& stderr_path);

/// A fresh directory under the system temp dir (TMPDIR, else /tmp), made with mkdtemp
/// ("<prefix>XXXXXX"), removed with everything in it by the destructor.
class ScopedTempDir {
public:
    explicit ScopedTempDir(const std::string& prefix = "pcbench_");
    ~ScopedTempDir();
    ScopedTempDir(const ScopedTempDir&) = delete;
    ScopedTempDir& operator=(const ScopedTempDir&) = delete;
    const std::string& path() const { return path_; }
    std::string file(const std::string& name) const { return path_ + "/" + name; }

private:
    std::string path_;
};

}  // namespace pcb
