#include "core/process.hpp"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <stdlib.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <thread>
#include <vector>

extern char** environ;

namespace pcb {

namespace {

using Clock = std::chrono::steady_clock;

std::string seconds_text(double s) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.3g", s);
    return buf;
}

// The last `keep` bytes of a file ("" when it cannot be read).
std::string read_tail(const std::string& path, size_t keep) {
    std::ifstream in(path, std::ios::binary | std::ios::ate);
    if (!in) return "";
    const std::streamoff size = in.tellg();
    const std::streamoff from =
        size > static_cast<std::streamoff>(keep) ? size - static_cast<std::streamoff>(keep) : 0;
    in.seekg(from);
    return std::string(std::istreambuf_iterator<char>(in), {});
}

// RAII for the spawn attribute and file-action objects.
struct SpawnSetup {
    posix_spawnattr_t attr;
    posix_spawn_file_actions_t actions;
    SpawnSetup() {
        posix_spawnattr_init(&attr);
        posix_spawn_file_actions_init(&actions);
    }
    ~SpawnSetup() {
        posix_spawn_file_actions_destroy(&actions);
        posix_spawnattr_destroy(&attr);
    }
};

// Reaps `pid` (retrying on EINTR); returns the wait status.
int reap(pid_t pid) {
    int st = 0;
    while (waitpid(pid, &st, 0) < 0 && errno == EINTR) {
    }
    return st;
}

}  // namespace

std::string valid_utf8(const std::string& s) {
    std::string out;
    out.reserve(s.size());
    const auto* b = reinterpret_cast<const unsigned char*>(s.data());
    const size_t n = s.size();
    for (size_t i = 0; i < n;) {
        const unsigned char c = b[i];
        size_t len = c < 0x80 ? 1 : (c >> 5) == 6 ? 2 : (c >> 4) == 14 ? 3 : (c >> 3) == 30 ? 4 : 0;
        bool ok = len > 0 && i + len <= n && !(len == 2 && c < 0xC2);
        for (size_t k = 1; ok && k < len; ++k) ok = (b[i + k] & 0xC0) == 0x80;
        if (ok && len == 3) {
            const unsigned cp = ((c & 0x0Fu) << 12) | ((b[i + 1] & 0x3Fu) << 6);
            ok = cp >= 0x800 && (cp < 0xD800 || cp > 0xDFFF);
        }
        if (ok && len == 4) {
            const unsigned cp = ((c & 0x07u) << 18) | ((b[i + 1] & 0x3Fu) << 12);
            ok = cp >= 0x10000 && cp <= 0x10FFFF;
        }
        if (ok) {
            out.append(s, i, len);
            i += len;
        } else {
            out += "\xEF\xBF\xBD";  // U+FFFD
            ++i;
        }
    }
    return out;
}

std::string describe(const ProcessResult& r) {
    if (r.timed_out)
        return "timed out after " + seconds_text(r.timeout_s) + " s (timeout_s) and was killed";
    const std::string after = " after " + seconds_text(r.seconds) + " s";
    if (r.signal != 0)
        return "was killed by signal " + std::to_string(r.signal) + " (" + strsignal(r.signal) +
               ")" + after;
    std::string s = "exited with status " + std::to_string(r.exit_status) + after;
    if (r.exit_status == 127)
        s += " (the shell found no such program; relative paths resolve in pcbench's working "
             "directory " +
             std::filesystem::current_path().string() + ")";
    return s;
}

std::string tail(const std::string& s, size_t n) {
    return s.size() <= n ? s : s.substr(s.size() - n);
}

std::string last_line(const std::string& s) {
    size_t end = s.find_last_not_of("\r\n \t");
    if (end == std::string::npos) return "";
    const size_t start = s.find_last_of('\n', end);
    return s.substr(start == std::string::npos ? 0 : start + 1,
                    end + 1 - (start == std::string::npos ? 0 : start + 1));
}

std::string shell_quote(const std::string& s) {
    std::string out = "'";
    for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return out + "'";
}

ProcessError::ProcessError(Raw, const std::string& what, const ProcessResult& r)
    : Error(what),
      command_(r.command),
      stdout_(valid_utf8(tail(r.stdout_text, kTail))),
      stderr_(valid_utf8(tail(r.stderr_text, kTail))),
      exit_status_(r.exit_status),
      signal_(r.signal),
      timed_out_(r.timed_out) {}

ProcessError::ProcessError(const std::string& who, const ProcessResult& r)
    : ProcessError(
          Raw{},
          who + ": command " + describe(r) +
              (last_line(r.stderr_text).empty()
                   ? std::string("; stderr is empty")
                   : "; last stderr line: " + valid_utf8(tail(last_line(r.stderr_text), 500))),
          r) {}

ProcessError ProcessError::bad_output(const std::string& message, const ProcessResult& r) {
    return ProcessError(Raw{}, message, r);
}

ProcessError::ProcessError(const std::string& what, const ProcessError& from)
    : Error(what),
      command_(from.command_),
      stdout_(from.stdout_),
      stderr_(from.stderr_),
      exit_status_(from.exit_status_),
      signal_(from.signal_),
      timed_out_(from.timed_out_) {}

ProcessError ProcessError::with_prefix(const std::string& prefix) const {
    return ProcessError(prefix + what(), *this);
}

ProcessResult run_shell(const std::string& command, double timeout_s,
                        const std::string& stdout_path, const std::string& stderr_path) {
    ProcessResult r;
    r.command = command;
    r.timeout_s = timeout_s > 0 ? timeout_s : 0;
    SpawnSetup sp;
    // Own process group (pgid = the child's pid), clean signal mask, default dispositions for
    // what a harness may ignore or handle (SIGPIPE, SIGINT, ...).
    sigset_t empty, defaults;
    sigemptyset(&empty);
    sigemptyset(&defaults);
    for (int sig : {SIGPIPE, SIGINT, SIGTERM, SIGQUIT, SIGHUP, SIGCHLD, SIGALRM, SIGUSR1, SIGUSR2})
        sigaddset(&defaults, sig);
    posix_spawnattr_setflags(
        &sp.attr, POSIX_SPAWN_SETPGROUP | POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF);
    posix_spawnattr_setpgroup(&sp.attr, 0);
    posix_spawnattr_setsigmask(&sp.attr, &empty);
    posix_spawnattr_setsigdefault(&sp.attr, &defaults);
    posix_spawn_file_actions_addopen(&sp.actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
    posix_spawn_file_actions_addopen(&sp.actions, STDOUT_FILENO, stdout_path.c_str(),
                                     O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_addopen(&sp.actions, STDERR_FILENO, stderr_path.c_str(),
                                     O_WRONLY | O_CREAT | O_TRUNC, 0644);
#if defined(__GLIBC__) && (__GLIBC__ > 2 || (__GLIBC__ == 2 && __GLIBC_MINOR__ >= 34))
    // Files the harness's other threads have open (not all O_CLOEXEC) stay out of the child.
    posix_spawn_file_actions_addclosefrom_np(&sp.actions, STDERR_FILENO + 1);
#endif
    std::string sh = "/bin/sh", dash_c = "-c", cmd = command;
    char* argv[] = {sh.data(), dash_c.data(), cmd.data(), nullptr};
    pid_t pid = 0;
    const auto t0 = Clock::now();
    const int rc = posix_spawn(&pid, "/bin/sh", &sp.actions, &sp.attr, argv, environ);
    if (rc != 0)
        throw Error("cannot start /bin/sh -c " + shell_quote(command) + ": " + std::strerror(rc));

    // Poll for the end without reaping (WNOWAIT): the zombie keeps the group id reserved while
    // the rest of the group is killed.
    auto elapsed = [&] { return std::chrono::duration<double>(Clock::now() - t0).count(); };
    auto sleep_for = std::chrono::milliseconds(1);
    for (;;) {
        siginfo_t info;
        std::memset(&info, 0, sizeof info);
        const int w = waitid(P_PID, static_cast<id_t>(pid), &info, WEXITED | WNOHANG | WNOWAIT);
        if (w < 0 && errno == EINTR) continue;
        if (w < 0 || info.si_pid == pid) break;  // ended (or not our child any more: reap below)
        if (r.timeout_s > 0 && elapsed() >= r.timeout_s) {
            r.timed_out = true;
            break;
        }
        std::this_thread::sleep_for(sleep_for);
        sleep_for = std::min(sleep_for * 2, std::chrono::milliseconds(20));
    }
    kill(-pid, SIGKILL);  // the whole group: a timed-out shell, or children left behind
    const int st = reap(pid);
    r.seconds = elapsed();
    if (r.timed_out) {
        r.signal = SIGKILL;
    } else if (WIFEXITED(st)) {
        r.exit_status = WEXITSTATUS(st);
    } else if (WIFSIGNALED(st)) {
        r.signal = WTERMSIG(st);
    }
    r.stdout_text = read_tail(stdout_path, ProcessResult::kOutputKept);
    r.stderr_text = read_tail(stderr_path, ProcessResult::kOutputKept);
    return r;
}

ScopedTempDir::ScopedTempDir(const std::string& prefix) {
    std::error_code ec;
    std::filesystem::path base = std::filesystem::temp_directory_path(ec);
    if (ec) base = "/tmp";
    std::string templ = (base / (prefix + "XXXXXX")).string();
    std::vector<char> buf(templ.begin(), templ.end());
    buf.push_back('\0');
    if (!mkdtemp(buf.data()))
        throw Error("cannot create a temporary directory " + templ + ": " + std::strerror(errno));
    path_ = buf.data();
}

ScopedTempDir::~ScopedTempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
}

}  // namespace pcb
