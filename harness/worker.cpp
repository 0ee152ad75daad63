#include "harness/worker.hpp"

#include <dirent.h>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <map>
#include <set>

#include "core/error.hpp"
#include "core/fs.hpp"
#include "harness/dataset_cache.hpp"
#include "harness/execute.hpp"
#include "harness/identity.hpp"
#include "harness/stage_cache.hpp"
#include "harness/store.hpp"

extern char** environ;

namespace pcb {

bool is_worker_invocation(int argc, char** argv) {
    return argc >= 2 && std::strcmp(argv[1], kWorkerFlag) == 0;
}

std::string self_executable() {
    char buf[4096];
    const ssize_t n = readlink("/proc/self/exe", buf, sizeof buf - 1);
    if (n <= 0) throw Error(std::string("cannot resolve /proc/self/exe: ") + std::strerror(errno));
    return std::string(buf, static_cast<size_t>(n));
}

std::string describe_wait_status(int status) {
    if (status < 0) return "an unknown status";
    if (WIFSIGNALED(status)) {
        const int sig = WTERMSIG(status);
        const char* name = sigabbrev_np(sig);
        return "signal " + std::to_string(sig) + " (SIG" + (name ? name : "?") + ": " +
               strsignal(sig) + ")";
    }
    if (WIFEXITED(status)) return "exit status " + std::to_string(WEXITSTATUS(status));
    return "wait status " + std::to_string(status);
}

// ---------------------------------------------------------------------------------------------
// Worker side.

namespace {

// Writes one line to fd 3 in full (the parent reads lines).
void answer(const std::string& line) {
    std::string s = line + "\n";
    const char* p = s.data();
    size_t left = s.size();
    while (left > 0) {
        const ssize_t n = write(3, p, left);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) std::_Exit(3);  // the parent is gone
        p += n, left -= static_cast<size_t>(n);
    }
}

}  // namespace

int worker_main(int argc, char** argv) {
    // Core dumps off: a crashing method must not fill the disk with cores of a 10 GB process.
    const rlimit no_core{0, 0};
    setrlimit(RLIMIT_CORE, &no_core);
    // Die with the parent (a killed `pcbench run` must not leave workers computing).
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (getppid() == 1) return 3;
    // The parent decides when to stop: Ctrl-C, or a batch system's scancel (which signals every
    // process of the job), lets the run in flight finish; the parent's death kills us anyway.
    signal(SIGINT, SIG_IGN);
    signal(SIGTERM, SIG_IGN);
    // Library output to stdout would interleave with nothing of ours: send it to stderr.
    dup2(2, 1);
    if (argc != 6) {
        std::cerr << "pcbench worker: expected " << kWorkerFlag << " DIR THREADS KEEP DISK\n";
        return 2;
    }
    ExecOptions opt;
    opt.out_dir = argv[2];
    opt.threads = std::atoi(argv[3]);
    opt.keep_outputs = std::strcmp(argv[4], "1") == 0;
    Plan plan;
    try {
        plan = load_stored_plan(opt.out_dir);
    } catch (const std::exception& e) {
        std::cerr << "pcbench worker: " << e.what() << "\n";
        return 2;
    }
    std::map<std::string, const Run*> by_id;
    for (const auto& r : plan.runs) by_id[r.run_id] = &r;
    DatasetCache items({});
    StageCache stages;
    if (std::strlen(argv[5]) > 0) stages.set_disk(argv[5]);
    auto expect = [&](const Run& r) {
        items.expect(r);
        for (const auto& k : stage_cache_keys(r)) stages.expect(k);
    };
    auto release = [&](const Run& r) {
        items.release(r);
        for (const auto& k : stage_cache_keys(r)) stages.release(k);
    };
    std::set<std::string> expected;  // runs announced and not yet released
    for (std::string line; std::getline(std::cin, line);) {
        if (line.empty()) continue;
        ojson msg;
        try {
            msg = ojson::parse(line);
        } catch (const std::exception& e) {
            answer(ojson{{"error", std::string("bad message: ") + e.what()}}.dump());
            continue;
        }
        for (const char* key : {"expect", "release"}) {
            if (!msg.contains(key)) continue;
            for (const auto& id : msg[key]) {
                auto it = by_id.find(id.get<std::string>());
                if (it == by_id.end()) continue;
                const bool announce = std::strcmp(key, "expect") == 0;
                if (announce == (expected.count(it->first) > 0)) continue;  // already so
                if (announce) {
                    expect(*it->second);
                    expected.insert(it->first);
                } else {
                    release(*it->second);
                    expected.erase(it->first);
                }
            }
        }
        if (!msg.contains("run_id")) continue;  // a release only: no answer
        const std::string id = msg["run_id"].get<std::string>();
        auto it = by_id.find(id);
        if (it == by_id.end()) {
            answer(ojson{{"error", "run " + id + " is not in the plan of " + opt.out_dir +
                                       "/manifest.json (the manifest changed under the sweep?)"}}
                       .dump());
            continue;
        }
        const Run& run = *it->second;
        if (!expected.count(id)) {
            expect(run);
            expected.insert(id);
        }
        ojson record;
        try {
            if (msg.value("rescore", false)) {
                const RunRecord stored = read_record(record_path(opt.out_dir, id));
                record = to_json(rescore_run(plan, run, stored, opt, items, &stages));
            } else {
                record = to_json(execute_run(plan, run, opt, items, &stages));
            }
        } catch (const std::exception& e) {
            record = ojson{{"error", e.what()}};
        }
        release(run);
        expected.erase(id);
        answer(record.dump());
    }
    return 0;
}

// ---------------------------------------------------------------------------------------------
// Parent side.

Worker::Worker(const std::string& exe, const std::vector<std::string>& args) {
    int to[2], from[2];
    if (pipe2(to, O_CLOEXEC) != 0) throw Error(std::string("pipe: ") + std::strerror(errno));
    if (pipe2(from, O_CLOEXEC) != 0) {
        close(to[0]), close(to[1]);
        throw Error(std::string("pipe: ") + std::strerror(errno));
    }
    posix_spawn_file_actions_t actions;
    posix_spawnattr_t attr;
    posix_spawn_file_actions_init(&actions);
    posix_spawnattr_init(&attr);
    posix_spawn_file_actions_adddup2(&actions, to[0], 0);
    posix_spawn_file_actions_adddup2(&actions, from[1], 3);
    sigset_t empty, defaults;
    sigemptyset(&empty);
    sigemptyset(&defaults);
    for (int s : {SIGINT, SIGTERM, SIGPIPE, SIGCHLD}) sigaddset(&defaults, s);
    posix_spawnattr_setflags(
        &attr, POSIX_SPAWN_SETPGROUP | POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF);
    posix_spawnattr_setpgroup(&attr, 0);
    posix_spawnattr_setsigmask(&attr, &empty);
    posix_spawnattr_setsigdefault(&attr, &defaults);
    std::vector<std::string> all = {exe, kWorkerFlag};
    all.insert(all.end(), args.begin(), args.end());
    std::vector<char*> cargv;
    for (auto& a : all) cargv.push_back(a.data());
    cargv.push_back(nullptr);
    const int rc = posix_spawn(&pid_, exe.c_str(), &actions, &attr, cargv.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    posix_spawnattr_destroy(&attr);
    close(to[0]);
    close(from[1]);
    if (rc != 0) {
        close(to[1]), close(from[0]);
        throw Error("cannot start a worker process (" + exe + "): " + std::strerror(rc));
    }
    to_fd_ = to[1];
    result_fd_ = from[0];
}

Worker::~Worker() {
    if (!reaped_) {
        kill_all();
        reap();
    }
    if (to_fd_ >= 0) close(to_fd_);
    if (result_fd_ >= 0) close(result_fd_);
}

bool Worker::send(const std::string& line) {
    if (to_fd_ < 0) return false;
    const std::string s = line + "\n";
    const char* p = s.data();
    size_t left = s.size();
    while (left > 0) {
        const ssize_t n = write(to_fd_, p, left);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) return false;  // EPIPE: the worker is gone (SIGPIPE is ignored by the runner)
        p += n, left -= static_cast<size_t>(n);
    }
    return true;
}

std::vector<std::string> Worker::read_lines(bool& eof) {
    eof = false;
    char buf[65536];
    while (true) {
        const ssize_t n = read(result_fd_, buf, sizeof buf);
        if (n < 0 && errno == EINTR) continue;
        if (n == 0) eof = true;
        if (n <= 0) break;
        buffer_.append(buf, static_cast<size_t>(n));
        if (static_cast<size_t>(n) < sizeof buf) break;
    }
    std::vector<std::string> lines;
    for (size_t nl; (nl = buffer_.find('\n')) != std::string::npos;) {
        lines.push_back(buffer_.substr(0, nl));
        buffer_.erase(0, nl + 1);
    }
    return lines;
}

namespace {

// The children of `pid` (every thread's), from /proc/<pid>/task/<tid>/children.
std::vector<pid_t> children_of(pid_t pid) {
    std::vector<pid_t> out;
    const std::string tasks = "/proc/" + std::to_string(pid) + "/task";
    DIR* d = opendir(tasks.c_str());
    if (!d) return out;
    while (const dirent* e = readdir(d)) {
        if (e->d_name[0] == '.') continue;
        std::ifstream in(tasks + "/" + e->d_name + "/children");
        for (pid_t c; in >> c;) out.push_back(c);
    }
    closedir(d);
    return out;
}

std::vector<pid_t> tree_of(pid_t root) {
    std::vector<pid_t> all = {root};
    for (size_t i = 0; i < all.size() && all.size() < 4096; ++i)
        for (pid_t c : children_of(all[i])) all.push_back(c);
    return all;
}

size_t resident_of(pid_t pid) {
    std::ifstream in("/proc/" + std::to_string(pid) + "/statm");
    size_t size = 0, resident = 0;
    if (!(in >> size >> resident)) return 0;
    return resident * static_cast<size_t>(sysconf(_SC_PAGESIZE));
}

}  // namespace

size_t Worker::resident_bytes() const {
    if (reaped_) return 0;
    size_t total = 0;
    for (pid_t p : tree_of(pid_)) total += resident_of(p);
    return total;
}

void Worker::kill_all() {
    if (reaped_ || pid_ <= 0) return;
    // Descendants first (an external command runs in a process group of its own), then the
    // worker's group.
    for (pid_t p : tree_of(pid_)) {
        if (p == pid_) continue;
        const pid_t g = getpgid(p);
        if (g > 0 && g != getpgrp()) kill(-g, SIGKILL);
        kill(p, SIGKILL);
    }
    kill(-pid_, SIGKILL);
    kill(pid_, SIGKILL);
}

int Worker::reap() {
    if (reaped_) return status_;
    int status = 0;
    while (waitpid(pid_, &status, 0) < 0 && errno == EINTR) {
    }
    reaped_ = true;
    status_ = status;
    return status_;
}

int Worker::finish() {
    if (reaped_) return -1;
    if (to_fd_ >= 0) close(to_fd_), to_fd_ = -1;
    return reap();
}

}  // namespace pcb
