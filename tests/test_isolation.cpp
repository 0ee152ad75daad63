// Isolated runs (harness/worker.hpp): methods that really segfault, abort, hang and allocate
// without bound each cost their own run — recorded crashed (with the signal), timeout or
// out_of_memory — while the sweep goes on, and are retried on resume; records are the same
// isolated and in-process, with one or two workers; the stage cache spares recomputation across
// runs of one worker and, through its disk tier, across workers.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <thread>

#include "core/error.hpp"
#include "core/fs.hpp"
#include "core/registry.hpp"
#include "harness/execute.hpp"
#include "harness/manifest.hpp"
#include "harness/outputs.hpp"
#include "harness/runner.hpp"
#include "harness/stage_cache.hpp"
#include "harness/store.hpp"
#include "harness/worker.hpp"
#include "test_util.hpp"

namespace pcb {
namespace {

using test::TempDir;

// A filter that misbehaves as asked: `mode` = segv (writes through a null pointer), abort,
// hang (sleeps forever), alloc (allocates and touches 32 MiB blocks without end), exit (exit 7),
// or ok (returns its input).
struct Misbehave final : CloudStage {
    explicit Misbehave(const Params& p) : mode_(p.str("mode")) {}
    Cloud apply(const Cloud& in, Context&) const override {
        if (in.empty()) throw Error("test_misbehave: empty input cloud");
        if (mode_ == "segv") {
            volatile int* volatile p = nullptr;
            *p = 1;
        } else if (mode_ == "abort") {
            std::abort();
        } else if (mode_ == "hang") {
            while (true) std::this_thread::sleep_for(std::chrono::seconds(1));
        } else if (mode_ == "alloc") {
            std::vector<std::unique_ptr<char[]>> blocks;
            while (true) {
                constexpr size_t kBlock = size_t{32} << 20;
                blocks.emplace_back(new char[kBlock]);
                for (size_t i = 0; i < kBlock; i += 4096) blocks.back()[i] = 1;  // resident
                std::this_thread::sleep_for(std::chrono::milliseconds(5));
            }
        } else if (mode_ == "exit") {
            std::_Exit(7);
        }
        return in;
    }
    std::string mode_;
};
PCB_REGISTER_FILTER("test_misbehave", Misbehave, 1,
                    "tests only: segfaults, aborts, hangs, allocates without bound or exits, as "
                    "`mode` says",
                    param("mode", "ok", one_of({"ok", "segv", "abort", "hang", "alloc", "exit"}),
                          "what to do"));

std::string misbehaving_manifest() {
    return R"({"name": "isolation_test", "seed": 2,
      "dataset": {"generator": "mesh_sample",
                  "params": {"mesh": "bunny00", "points": 500, "gt_points": 500}},
      "limits": {"wall_s": 60},
      "stages": {"filter": [
        {"method": "identity"},
        {"method": "test_misbehave", "label": "segv", "params": {"mode": "segv"}},
        {"method": "test_misbehave", "label": "abort", "params": {"mode": "abort"}},
        {"method": "test_misbehave", "label": "exit", "params": {"mode": "exit"}},
        {"method": "test_misbehave", "label": "hang", "params": {"mode": "hang"},
         "limits": {"wall_s": 1.5}},
        {"method": "test_misbehave", "label": "alloc", "params": {"mode": "alloc"},
         "limits": {"memory_mb": 400}},
        {"method": "voxel_grid_pcl", "params": {"leaf_m": 0.02}}]},
      "metrics": ["chamfer_l1_avg", "points_out"]})";
}

Plan plan_in(const TempDir& dir, const std::string& text) {
    test::write_text(dir.file("m.json"), text);
    return load_plan(dir.file("m.json"));
}

std::map<std::string, RunRecord> by_label(const std::string& out, const Plan& plan) {
    const auto stored = load_records(out);
    std::map<std::string, RunRecord> m;
    for (const auto& r : plan.runs) m[r.stages[0].label] = stored.at(r.run_id);
    return m;
}

TEST(Isolation, CrashesHangsAndBlowUpsCostOneRunEach) {
    TempDir dir;
    const Plan plan = plan_in(dir, misbehaving_manifest());
    ASSERT_EQ(plan.runs.size(), 7u);
    EXPECT_EQ(plan.runs[4].limits.wall_s, 1.5);  // the entry's own limit replaces the top level
    EXPECT_EQ(plan.runs[5].limits.wall_s, 60);
    EXPECT_EQ(plan.runs[5].limits.memory_mb, 400);
    RunOptions opt;
    opt.out_dir = dir.file("out");
    opt.jobs = 2;
    opt.isolate = true;
    opt.progress = false;
    auto cores = [] {  // core files in the working directory (core_pattern "core")
        std::set<std::string> out;
        for (const auto& f : test::list_files("."))
            if (f.rfind("core", 0) == 0 && std::filesystem::is_regular_file(f)) out.insert(f);
        return out;
    };
    const auto cores_before = cores();
    const auto t0 = std::chrono::steady_clock::now();
    const RunSummary s = run_plan(plan, opt);
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_EQ(s.ok, 2u);
    EXPECT_EQ(s.failed, 5u);
    EXPECT_EQ(s.by_status.at("crashed"), 3u);
    EXPECT_EQ(s.by_status.at("timeout"), 1u);
    EXPECT_EQ(s.by_status.at("out_of_memory"), 1u);
    EXPECT_EQ(s.problems.size(), 5u);
    EXPECT_LT(wall, 40.0);

    auto r = by_label(opt.out_dir, plan);
    EXPECT_EQ(r["identity"].status, "ok");
    EXPECT_EQ(r[plan.runs[6].stages[0].label].status, "ok");
    EXPECT_EQ(r["segv"].status, "crashed");
    EXPECT_EQ(r["segv"].worker["signal"], SIGSEGV);
    EXPECT_NE(r["segv"].error.value_or("").find("signal 11 (SIGSEGV"), std::string::npos)
        << r["segv"].error.value_or("");
    EXPECT_EQ(r["abort"].worker["signal"], SIGABRT);
    EXPECT_EQ(r["exit"].worker["exit_status"], 7);
    EXPECT_EQ(r["hang"].status, "timeout");
    EXPECT_NE(r["hang"].error.value_or("").find("wall-time limit of 1.5 s"), std::string::npos);
    EXPECT_EQ(r["alloc"].status, "out_of_memory");
    EXPECT_GE(r["alloc"].worker["peak_resident_mb"].get<double>(), 400.0);
    EXPECT_LT(r["alloc"].worker["peak_resident_mb"].get<double>(), 2000.0);
    for (const auto& [label, rec] : r) {
        EXPECT_TRUE(!rec.provenance.is_null()) << label;
        EXPECT_EQ(rec.axes["filter"], label);
    }
    // No core file was written by the crashing workers (core dumps are off in workers).
    EXPECT_EQ(cores(), cores_before);

    // Resume: the ok runs are skipped, every other status is retried (and misbehaves again).
    const RunSummary again = run_plan(plan, opt);
    EXPECT_EQ(again.skipped, 2u);
    EXPECT_EQ(again.failed, 5u);
}

// A worker's own settings: no core dumps; a job it does not know is answered with an error.
TEST(Isolation, WorkersHaveCoreDumpsOff) {
    TempDir dir;
    const Plan plan = plan_in(dir, misbehaving_manifest());
    save_manifest(dir.file("out"), plan);
    Worker w(self_executable(), {dir.file("out"), "1", "0", ""});
    std::string line, core;
    // The worker sets it at start: wait for its first answer to be sure it got there.
    ASSERT_TRUE(w.send(R"({"run_id": "nope"})"));
    bool eof = false;
    std::vector<std::string> lines;
    for (int tries = 0; tries < 200 && lines.empty() && !eof; ++tries) {
        lines = w.read_lines(eof);
        if (lines.empty()) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    ASSERT_EQ(lines.size(), 1u);
    EXPECT_NE(lines[0].find("is not in the plan"), std::string::npos) << lines[0];
    std::ifstream limits("/proc/" + std::to_string(w.pid()) + "/limits");
    while (std::getline(limits, line))
        if (line.rfind("Max core file size", 0) == 0) core = line;
    EXPECT_NE(core.find(" 0 "), std::string::npos) << core;
    EXPECT_EQ(w.finish(), 0);
}

// The same records isolated (one and two workers) and in-process, for a plan whose stage
// outputs are shared between runs and between pairs of views; the slow filter is computed once
// per distinct scan by one worker, and at most once per scan and worker by two (the disk tier
// spares most of those).
TEST(Isolation, SameRecordsIsolatedAndInProcess) {
    TempDir dir;
    const Plan plan = plan_in(dir, test::kSharedViewsManifest);
    ASSERT_EQ(plan.runs.size(), 12u);
    const std::string calls = dir.file("calls.txt");
    setenv("PCB_TEST_CALL_LOG", calls.c_str(), 1);
    auto count_calls = [&] {
        std::ifstream in(calls);
        size_t n = 0;
        for (std::string l; std::getline(in, l);) ++n;
        std::remove(calls.c_str());
        return n;
    };
    std::map<std::string, std::map<std::string, ojson>> results;  // comparable() JSON forms
    for (const auto& [name, isolate, jobs] :
         {std::tuple{"in-process", false, 1}, {"isolated-1", true, 1}, {"isolated-2", true, 2}}) {
        RunOptions opt;
        opt.out_dir = dir.file(name);
        opt.jobs = jobs;
        opt.isolate = isolate;
        opt.progress = false;
        const RunSummary s = run_plan(plan, opt);
        EXPECT_EQ(s.ok, 12u) << name;
        const size_t n = count_calls();
        if (jobs == 1)
            EXPECT_EQ(n, 4u) << name << ": one call per distinct scan";
        else
            EXPECT_LE(n, 6u) << name << ": at most one per scan and worker";
        for (const auto& [id, rec] : load_records(opt.out_dir))
            results[name][id] = test::comparable(rec);
        EXPECT_FALSE(std::filesystem::exists(opt.out_dir + "/stage_cache")) << "left behind";
    }
    unsetenv("PCB_TEST_CALL_LOG");
    ASSERT_EQ(results["in-process"].size(), 12u);
    for (const char* name : {"isolated-1", "isolated-2"})
        for (const auto& [id, rec] : results["in-process"]) {
            ASSERT_TRUE(results[name].count(id)) << name << " " << id;
            EXPECT_EQ(results[name][id].dump(), rec.dump()) << name << " " << id;
        }
}

// The disk tier: an output computed by one cache (one worker) is read by another sharing the
// folder, bit for bit with its counts and seconds; a damaged file is computed again.
TEST(Isolation, StageCacheDiskTierSharesBetweenCaches) {
    TempDir dir;
    StageOutput o;
    o.cloud.points = {{1, 2, 3}, {4, 5, 6}};
    o.cloud.normals = {{0, 0, 1}, {0, 1, 0}};
    o.keypoints = Keypoints{{{1, 2, 3}}, {0}, {0.5f}};
    o.counts = {{"neurons", 20.0}, {"signals", 1e6}};
    o.seconds = 0.25;
    StageCache a, b;
    a.set_disk(dir.path);
    b.set_disk(dir.path);
    int made = 0;
    auto make = [&] {
        ++made;
        return o;
    };
    a.expect("k"), b.expect("k");
    const auto x = a.get("k", make);
    const auto y = b.get("k", make);
    EXPECT_EQ(made, 1);
    EXPECT_EQ(b.disk_hits(), 1u);
    EXPECT_EQ(b.computed(), 0u);
    EXPECT_EQ(encode_stage_output(*y), encode_stage_output(o));
    EXPECT_EQ(y->seconds, 0.25);
    EXPECT_EQ(y->counts, o.counts);
    // Refused, so computed again (and the file rewritten): a file with one byte flipped anywhere
    // (the checksum), another key's file under this key's name, a truncated file.
    const std::vector<std::string> files = test::list_files(dir.path);
    ASSERT_EQ(files.size(), 1u);
    const std::string good = read_file(dir.file(files[0]));
    b.expect("k2");
    b.get("k2", make);  // the same output under another key
    ASSERT_EQ(made, 2);
    std::string other_key;
    for (const auto& f : test::list_files(dir.path))
        if (f != files[0]) other_key = read_file(dir.file(f));
    ASSERT_FALSE(other_key.empty());
    std::string flipped = good;
    flipped[flipped.size() - 20] ^= 1;  // inside the keypoints' payload
    int expect_made = made;
    for (const std::string& bad : {flipped, other_key, good.substr(0, good.size() / 2)}) {
        test::write_text(dir.file(files[0]), bad);
        StageCache c;
        c.set_disk(dir.path);
        c.expect("k");
        const auto z = c.get("k", make);
        EXPECT_EQ(made, ++expect_made);
        EXPECT_EQ(c.disk_hits(), 0u);
        EXPECT_EQ(encode_stage_output(*z), encode_stage_output(o));
        EXPECT_EQ(read_file(dir.file(files[0])), good) << "rewritten";
    }
    // A descriptor's output (kept keypoints and their rows) goes through the disk too, bit for
    // bit; rows that do not match the keypoints are refused (then computed again).
    StageOutput d;
    d.keypoints = Keypoints{{{1, 2, 3}, {4, 5, 6}}, {0, 1}, {0.5f, 0.25f}};
    d.features = Features{"shot", 3, {1.f, 2.f, 3.f, 4.f, 5.f, -0.f}};
    d.counts = {{"keypoints_dropped", 1.0}};
    d.seconds = 0.5;
    const StageOutput back = decode_stage_output(encode_stage_output(d), "test");
    ASSERT_TRUE(back.features.has_value());
    EXPECT_EQ(back.features->descriptor, "shot");
    EXPECT_EQ(back.features->dim, 3);
    EXPECT_EQ(back.features->data, d.features->data);
    EXPECT_TRUE(std::signbit(back.features->data[5]));
    EXPECT_EQ(encode_stage_output(back), encode_stage_output(d));
    d.features->data.resize(3);  // one row for two keypoints
    EXPECT_THROW(decode_stage_output(encode_stage_output(d), "test"), Error);
}

TEST(Isolation, DescribesWaitStatuses) {
    EXPECT_EQ(describe_wait_status(SIGSEGV), "signal 11 (SIGSEGV: Segmentation fault)");
    EXPECT_EQ(describe_wait_status(3 << 8), "exit status 3");
}

}  // namespace
}  // namespace pcb

namespace pcb {
namespace {

// Through the CLI: a run past its wall-time limit (an external command that sleeps) is killed
// with the processes it started, recorded `timeout`, and listed in the summary; the other run is
// ok; the exit status says a run did not succeed.
TEST(IsolationCli, ListsRunsThatAreNotOk) {
    TempDir dir;
    test::write_text(dir.file("m.json"), R"({"name": "iso_cli",
      "dataset": {"generator": "mesh_sample",
                  "params": {"mesh": "bunny00", "points": 300, "gt_points": 300}},
      "stages": {"filter": [
        {"method": "identity"},
        {"method": "external_filter", "label": "sleeper", "limits": {"wall_s": 1},
         "params": {"command": "sleep 30; cp {input} {output}", "input_format": "xyz"}}]},
      "metrics": ["points_out"]})");
    const auto t0 = std::chrono::steady_clock::now();
    const auto r = test::run_command(
        {PCB_CLI, "run", dir.file("m.json"), "--out", dir.file("out"), "--jobs", "2", "-q"});
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_EQ(r.status, 1) << r.output;
    EXPECT_LT(wall, 20.0) << "the sleeping command was not killed";
    EXPECT_NE(r.err.find("runs not ok: 1 timeout"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("timeout  mesh_sample / bunny00 / sleeper: the run passed its wall-time "
                         "limit of 1.0 s"),
              std::string::npos)
        << r.err;
    // No `sleep` of ours is left running.
    const auto ps = test::run_command({"/usr/bin/pgrep", "-f", "sleep 30; cp"});
    EXPECT_NE(ps.status, 0) << ps.out;
}

}  // namespace
}  // namespace pcb
