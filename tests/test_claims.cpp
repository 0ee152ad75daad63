// Run claims (harness/claims.hpp): one process per run when several share a results folder, and
// stale claims (a dead process, another host's claim past its age, a half-written claim) taken
// over; then two real `pcbench run` processes on one folder computing every run exactly once.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "harness/claims.hpp"
#include "harness/provenance.hpp"
#include "test_util.hpp"

namespace pcb {
namespace {

namespace fs = std::filesystem;
using test::TempDir;
using test::write_text;

void age(const std::string& path, int minutes) {
    fs::last_write_time(path, fs::file_time_type::clock::now() - std::chrono::minutes(minutes));
}

long dead_pid() {  // a child that has exited and been reaped
    const pid_t child = fork();
    if (child == 0) _exit(0);
    int status = 0;
    waitpid(child, &status, 0);
    return child;
}

TEST(Claims, OneHolderAtATime) {
    TempDir dir;
    RunClaims a(dir.path), b(dir.path);
    EXPECT_TRUE(a.try_claim("r1"));
    EXPECT_FALSE(b.try_claim("r1"));  // held by a live process (this one)
    ClaimHolder h;
    ASSERT_TRUE(a.holder("r1", h));
    EXPECT_EQ(h.pid, static_cast<long>(getpid()));
    EXPECT_EQ(h.host, host_name());
    EXPECT_TRUE(b.try_claim("r2"));
    a.release("r1");
    EXPECT_FALSE(a.holder("r1", h));
    EXPECT_TRUE(b.try_claim("r1"));
}

TEST(Claims, StaleClaimsAreTakenOver) {
    TempDir dir;
    RunClaims claims(dir.path, /*stale_after_s=*/3600);
    const std::string folder = dir.path + "/claims/";
    write_text(folder + "dead", std::to_string(dead_pid()) + " " + host_name() + " t\n");
    EXPECT_TRUE(claims.try_claim("dead"));  // its process is gone
    write_text(folder + "far", "123 another-host 2026-01-01T00:00:00Z\n");
    EXPECT_FALSE(claims.try_claim("far"));  // cannot be checked, and young
    age(folder + "far", 61 * 60);
    EXPECT_TRUE(claims.try_claim("far"));  // older than stale_after_s
    write_text(folder + "half", "");
    EXPECT_FALSE(claims.try_claim("half"));  // maybe being written right now
    age(folder + "half", 2);
    EXPECT_TRUE(claims.try_claim("half"));  // a killed writer's
    ClaimHolder h;
    for (const char* id : {"dead", "far", "half"}) {
        ASSERT_TRUE(claims.holder(id, h)) << id;
        EXPECT_EQ(h.pid, static_cast<long>(getpid())) << id;
    }
}

std::string text_of(const std::string& path) {
    std::ifstream in(path);
    return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// A manifest of `runs` runs of an external filter that sleeps `sleep_s` and copies its input.
std::string sleepy_manifest(int runs, double sleep_s) {
    nlohmann::json k = nlohmann::json::array();
    for (int i = 1; i <= runs; ++i) k.push_back(i);
    nlohmann::json m = {
        {"name", "sleepy"},
        {"seed", 3},
        {"dataset",
         {{"generator", "mesh_sample"}, {"params", {{"points", 200}, {"gt_points", 200}}}}},
        {"stages",
         {{"f",
           {{{"method", "external_filter"},
             {"params",
              {{"command",
                "sleep " + nlohmann::json(sleep_s).dump() + " && cp {input} {output} # {k}"},
               {"output_format", "ply"}}},
             {"grid", {{"k", k}}}}}}}},
        {"metrics", {"points_out"}}};
    return m.dump(2);
}

int count_of(const std::string& summary, const std::string& what) {
    std::smatch m;
    if (!std::regex_search(summary, m, std::regex("([0-9]+) " + what))) return -1;
    return std::stoi(m[1]);
}

// Two `pcbench run` processes started together on one folder: both succeed, every run has its
// record, the two computed 24 runs between them (each exactly once), and no claim is left.
TEST(Claims, TwoProcessesShareOneFolder) {
    TempDir dir;
    const std::string manifest = dir.file("m.json");
    write_text(manifest, sleepy_manifest(24, 0.2));
    const std::string out = dir.file("out");
    const int a =
        test::spawn_command({PCB_CLI, "run", manifest, "--out", out, "-q"}, dir.file("a.log"));
    const int b =
        test::spawn_command({PCB_CLI, "run", manifest, "--out", out, "-q"}, dir.file("b.log"));
    int sa = 0, sb = 0;
    waitpid(a, &sa, 0);
    waitpid(b, &sb, 0);
    const std::string la = text_of(dir.file("a.log"));
    const std::string lb = text_of(dir.file("b.log"));
    ASSERT_TRUE(WIFEXITED(sa) && WEXITSTATUS(sa) == 0) << la;
    ASSERT_TRUE(WIFEXITED(sb) && WEXITSTATUS(sb) == 0) << lb;
    EXPECT_EQ(count_of(la, "ok,") + count_of(lb, "ok,"), 24) << la << lb;
    EXPECT_EQ(test::list_files(out + "/runs").size(), 24u);
    EXPECT_TRUE(fs::is_empty(out + "/claims"));
}

// SIGTERM mid-sweep (sent once the first record is stored): the process stops starting runs, the
// ones in flight finish and are stored (no half record, no claim left), it exits 143 saying so, and
// a rerun completes the sweep.
TEST(Claims, SigtermStopsCleanlyAndARerunCompletes) {
    TempDir dir;
    const std::string manifest = dir.file("m.json");
    write_text(manifest, sleepy_manifest(16, 0.3));
    const std::string out = dir.file("out");
    const int pid =
        test::spawn_command({PCB_CLI, "run", manifest, "--out", out, "-q"}, dir.file("a.log"));
    // Signal once the first record is stored (however loaded the machine is).
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
    while (std::chrono::steady_clock::now() < deadline &&
           (!fs::exists(out + "/runs") || test::list_files(out + "/runs").empty()))
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    kill(pid, SIGTERM);
    int status = 0;
    waitpid(pid, &status, 0);
    const std::string log = text_of(dir.file("a.log"));
    ASSERT_TRUE(WIFEXITED(status)) << log;
    EXPECT_EQ(WEXITSTATUS(status), 143) << log;
    EXPECT_NE(log.find("stopped by SIGTERM"), std::string::npos) << log;
    const size_t stored = test::list_files(out + "/runs").size();
    EXPECT_GT(stored, 0u) << log;
    EXPECT_LT(stored, 16u) << log;
    EXPECT_TRUE(fs::is_empty(out + "/claims"));
    const test::CommandResult again = test::run_command({PCB_CLI, "run", manifest, "--out", out});
    EXPECT_EQ(again.status, 0) << again.err;
    EXPECT_EQ(count_of(again.err, "already ok,"), static_cast<int>(stored)) << again.err;
    EXPECT_EQ(test::list_files(out + "/runs").size(), 16u);
}

// Every process below `root` (from /proc's parent links), deepest last.
std::vector<int> descendants(int root) {
    std::vector<int> out{root};
    for (size_t i = 0; i < out.size(); ++i)
        for (const auto& e : fs::directory_iterator("/proc")) {
            const std::string name = e.path().filename().string();
            if (name.find_first_not_of("0123456789") != std::string::npos) continue;
            std::ifstream stat(e.path() / "stat");
            std::string line;
            std::getline(stat, line);
            const size_t close = line.rfind(')');
            if (close == std::string::npos) continue;
            std::istringstream rest(line.substr(close + 2));
            char state = 0;
            int ppid = 0;
            rest >> state >> ppid;
            if (ppid == out[i]) out.push_back(std::stoi(name));
        }
    return out;
}

// A batch system's cancel (Slurm's scancel) signals every process of the job at once: pcbench,
// its workers and the programs their runs started. The runs that die of it are not results: no
// record says they failed or crashed; they are left to the rerun, which completes the sweep.
TEST(Claims, SigtermToEveryProcessLeavesTheKilledRunsUnrecorded) {
    TempDir dir;
    const std::string manifest = dir.file("m.json");
    write_text(manifest, sleepy_manifest(8, 1.0));
    const std::string out = dir.file("out");
    const int pid = test::spawn_command({PCB_CLI, "run", manifest, "--out", out, "-q", "-j", "2"},
                                        dir.file("a.log"));
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
    while (std::chrono::steady_clock::now() < deadline &&
           (!fs::exists(out + "/runs") || test::list_files(out + "/runs").empty()))
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    std::this_thread::sleep_for(std::chrono::milliseconds(300));  // the next runs' sleeps started
    const std::vector<int> all = descendants(pid);
    EXPECT_GT(all.size(), 2u);  // pcbench, its workers, the commands of the runs in flight
    for (int p : all) kill(p, SIGTERM);
    int status = 0;
    waitpid(pid, &status, 0);
    const std::string log = text_of(dir.file("a.log"));
    ASSERT_TRUE(WIFEXITED(status)) << log;
    EXPECT_EQ(WEXITSTATUS(status), 143) << log;
    const auto files = test::list_files(out + "/runs");
    EXPECT_LT(files.size(), 8u) << log;
    for (const auto& f : files) {
        const std::string rec = text_of(out + "/runs/" + f);
        EXPECT_NE(rec.find("\"status\": \"ok\""), std::string::npos) << f << ": " << rec;
    }
    EXPECT_TRUE(fs::is_empty(out + "/claims"));
    const test::CommandResult again = test::run_command({PCB_CLI, "run", manifest, "--out", out});
    EXPECT_EQ(again.status, 0) << again.err;
    EXPECT_EQ(test::list_files(out + "/runs").size(), 8u);
}

}  // namespace
}  // namespace pcb
