// core/process (PCL-free): /bin/sh -c COMMAND through posix_spawn in its own process group,
// exit status / signal / stdout / stderr captured, stdin from /dev/null, shell quoting, and a
// timeout that kills the whole group (the script and the children it started).
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <fstream>
#include <iterator>
#include <thread>

#include "core/process.hpp"
#include "test_util.hpp"

namespace pcb {
namespace {

using test::TempDir;
using Clock = std::chrono::steady_clock;

using test::py;

bool contains(const std::string& s, const std::string& part) {
    return s.find(part) != std::string::npos;
}

TEST(Process, CapturesExitStatusOutputAndSignals) {
    const TempDir dir;
    ProcessResult r = run_shell("echo out; echo err >&2; exit 7", 10, dir.file("o"), dir.file("e"));
    EXPECT_EQ(r.exit_status, 7);
    EXPECT_EQ(r.signal, 0);
    EXPECT_FALSE(r.timed_out);
    EXPECT_EQ(r.stdout_text, "out\n");
    EXPECT_EQ(r.stderr_text, "err\n");
    const std::string msg = ProcessError("who", r).what();
    EXPECT_TRUE(contains(msg, "who: command exited with status 7 after ")) << msg;
    EXPECT_TRUE(contains(msg, "last stderr line: err")) << msg;

    r = run_shell("kill -SEGV $$", 10, dir.file("o"), dir.file("e"));
    EXPECT_EQ(r.signal, SIGSEGV);
    EXPECT_TRUE(contains(ProcessError("who", r).what(), "killed by signal 11"));

    r = run_shell("read x; echo \"[$x]\"", 10, dir.file("o"), dir.file("e"));  // stdin: /dev/null
    EXPECT_TRUE(r.ok());
    EXPECT_EQ(r.stdout_text, "[]\n");

    // Quoting survives spaces and single quotes.
    r = run_shell("printf %s " + shell_quote("a b'c $HOME") + " > " + shell_quote(dir.file("q")),
                  10, dir.file("o"), dir.file("e"));
    ASSERT_TRUE(r.ok()) << r.stderr_text;
    std::ifstream in(dir.file("q"));
    EXPECT_EQ(std::string(std::istreambuf_iterator<char>(in), {}), "a b'c $HOME");
}

bool dead(int pid) {
    if (kill(pid, 0) != 0) return true;
    std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
    std::string token, state;
    stat >> token >> token >> state;  // pid (comm) state: a zombie waits for its reaper
    return state == "Z" || state.empty();
}

// Timeout: the whole process group (the script and a child it started) is killed in ~timeout_s.
TEST(Process, TimeoutKillsTheWholeGroup) {
    const TempDir dir;
    const std::string pids = dir.file("pids");
    const auto t0 = Clock::now();
    const ProcessResult r = run_shell(py("misbehave.py") + " hang x y " + shell_quote(pids), 1.0,
                                      dir.file("o"), dir.file("e"));
    const double s = std::chrono::duration<double>(Clock::now() - t0).count();
    EXPECT_TRUE(r.timed_out);
    EXPECT_EQ(r.signal, SIGKILL);
    EXPECT_GE(s, 0.99);
    EXPECT_LT(s, 3.0);
    EXPECT_TRUE(contains(ProcessError("who", r).what(), "timed out after 1 s (timeout_s)"));
    std::ifstream in(pids);
    int script = 0, child = 0;
    ASSERT_TRUE(in >> script >> child) << "the script did not start in time";
    bool gone = false;
    for (int k = 0; k < 200 && !gone; ++k) {
        gone = dead(script) && dead(child);
        if (!gone) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    EXPECT_TRUE(gone) << "pids " << script << " " << child << " survived";
}

TEST(Process, TailsAreValidUtf8AndLastLineSkipsBlanks) {
    EXPECT_EQ(valid_utf8("a\xff"
                         "b\xc3\xa9"),
              "a\xEF\xBF\xBD"
              "b\xc3\xa9");
    EXPECT_EQ(valid_utf8("\xe2\x82"), "\xEF\xBF\xBD\xEF\xBF\xBD");
    EXPECT_EQ(last_line("one\ntwo\n\n  \n"), "two");
    EXPECT_EQ(last_line(""), "");
    EXPECT_EQ(tail("abcdef", 2), "ef");
    EXPECT_EQ(shell_quote("it's"), "'it'\\''s'");
}

}  // namespace
}  // namespace pcb
