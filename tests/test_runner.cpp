// Runner and store end to end: records, failures, resume, shards, a SIGKILL midway, and the
// same numbers with --jobs 1 and --jobs 2.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>

#include <chrono>
#include <filesystem>
#include <set>
#include <thread>

#include "core/error.hpp"
#include "core/fs.hpp"
#include "harness/manifest.hpp"
#include "harness/runner.hpp"
#include "harness/store.hpp"
#include "test_util.hpp"

namespace pcb {
namespace {

using test::TempDir;

// Small sweep: 2 noise levels x (identity, 2 voxel sizes, random, a failing voxel) = 10 runs.
// leaf_m = 1e-7 overflows PCL's voxel index for a unit-size mesh, so that run fails.
std::string manifest_text(int points, const std::string& extra_leaves = "") {
    return R"({"name": "runner_test", "seed": 3,
      "dataset": {"generator": "mesh_sample",
                  "params": {"mesh": "bunny00", "points": )" +
           std::to_string(points) + R"(, "gt_points": )" + std::to_string(points) + R"(},
                  "grid": {"noise_sigma": [0.0, 0.003]}},
      "stages": {"filter": [
        {"method": "identity"},
        {"method": "voxel_grid_pcl", "grid": {"leaf_m": [0.01, 0.02)" +
           extra_leaves + R"(]}},
        {"method": "random_sample", "params": {"ratio": 0.3}},
        {"method": "voxel_grid_pcl", "label": "broken", "params": {"leaf_m": 1e-7}}]},
      "metrics": ["chamfer_l1_avg", "hausdorff", "points_out", "time_s"]})";
}

Plan plan_in(const TempDir& dir, const std::string& text) {
    const std::string path = dir.file("m.json");
    test::write_text(path, text);
    return load_plan(path);
}

using test::comparable;

TEST(Runner, RecordsFailuresAndResumes) {
    TempDir dir;
    const Plan plan = plan_in(dir, manifest_text(3000));
    ASSERT_EQ(plan.runs.size(), 10u);
    RunOptions opt;
    opt.out_dir = dir.file("out");
    opt.jobs = 2;
    opt.progress = false;
    const RunSummary first = run_plan(plan, opt);
    EXPECT_EQ(first.ok, 8u);
    EXPECT_EQ(first.failed, 2u);
    const auto records = load_records(opt.out_dir);
    ASSERT_EQ(records.size(), 10u);
    for (const auto& run : plan.runs) {
        const RunRecord& r = records.at(run.run_id);
        EXPECT_EQ(to_json(r)["schema"], "pcbench-run/1");
        EXPECT_EQ(r.axes, run.axes);
        const bool broken = run.stages[0].label == "broken";
        EXPECT_EQ(r.status, broken ? "failed" : "ok");
        if (broken) {
            EXPECT_NE(r.error.value_or("").find("use a larger leaf_m"), std::string::npos);
            continue;
        }
        EXPECT_GT(r.metrics.at("chamfer_l1_avg"), 0.0);
        EXPECT_EQ(r.counts.at("points_out"), r.metrics.at("points_out"));
        for (const char* key :
             {"git_commit", "git_dirty", "pcbench_version", "compiler", "pcl_version",
              "open3d_version", "cgal_version", "threads", "seed", "host", "start", "end"})
            EXPECT_TRUE(r.provenance.contains(key)) << key;
        EXPECT_EQ(r.provenance["seed"], run.seed);
    }
    // Resume: the ok runs are skipped, the failed ones run again (and fail again).
    const RunSummary second = run_plan(plan, opt);
    EXPECT_EQ(second.skipped, 8u);
    EXPECT_EQ(second.ok, 0u);
    EXPECT_EQ(second.failed, 2u);
    opt.resume = false;
    EXPECT_EQ(run_plan(plan, opt).ok, 8u);
}

TEST(Runner, ShardsPartitionThePlan) {
    TempDir dir;
    const Plan plan = plan_in(dir, manifest_text(500));
    // Each shard writes exactly its runs (the record ids new after it ran, against the id's own
    // first 8 hex digits modulo 3), no record twice, and together every run of the plan.
    std::set<std::string> seen;
    size_t total = 0;
    for (int i = 0; i < 3; ++i) {
        RunOptions opt;
        opt.out_dir = dir.file("out");
        opt.shard_index = i;
        opt.shard_count = 3;
        opt.progress = false;
        const RunSummary s = run_plan(plan, opt);
        total += s.in_shard;
        size_t fresh = 0;
        for (const auto& [id, record] : load_records(dir.file("out"))) {
            if (seen.count(id)) continue;
            ++fresh;
            seen.insert(id);
            EXPECT_EQ(std::stoull(id.substr(0, 8), nullptr, 16) % 3, static_cast<uint64_t>(i))
                << id << " written by shard " << i;
        }
        EXPECT_EQ(fresh, s.in_shard);
    }
    EXPECT_EQ(total, plan.runs.size());
    EXPECT_EQ(seen.size(), plan.runs.size());
    RunOptions bad;
    bad.out_dir = dir.file("out");
    bad.shard_index = 3;
    bad.shard_count = 3;
    EXPECT_THROW(run_plan(plan, bad), Error);
}

TEST(Runner, SameNumbersWithOneOrTwoJobs) {
    TempDir dir;
    const std::string manifest = dir.file("m.json");
    test::write_text(manifest, manifest_text(4000));
    for (const char* jobs : {"1", "2"}) {
        const auto r = test::run_command({PCB_CLI, "run", manifest, "--out",
                                          dir.file(std::string("jobs") + jobs), "--jobs", jobs});
        EXPECT_EQ(r.status, 1) << r.output;  // the broken runs fail in both
    }
    const auto one = load_records(dir.file("jobs1")), two = load_records(dir.file("jobs2"));
    ASSERT_EQ(one.size(), 10u);
    ASSERT_EQ(two.size(), one.size());
    for (const auto& [id, record] : one) {
        ASSERT_TRUE(two.count(id)) << id;
        EXPECT_EQ(comparable(record), comparable(two.at(id))) << id;
    }
}

// A stage's own counters (Context::counts) land in the record as counts."<name>.<stage>": GNG's
// signals and edges, FCSOR's checked clusters. The signal count of a GNG stopped by its size is
// known exactly: one insertion per lambda signals, from 2 seed neurons to `neurons` plus any
// neuron removed on the way.
TEST(Runner, StageCountsReachTheRecord) {
    TempDir dir;
    const Plan plan = plan_in(dir, R"({"name": "counts", "seed": 2,
      "dataset": {"generator": "mesh_sample", "params": {"mesh": "bunny00", "points": 3000}},
      "stages": {"smooth": [{"method": "gng", "params": {"neurons": 50, "lambda": 20}}],
                 "clean": [{"method": "fcsor", "params": {"k": 5, "clusters": 3}}]},
      "metrics": ["points_out"]})");
    RunOptions opt;
    opt.out_dir = dir.file("out");
    opt.progress = false;
    ASSERT_EQ(run_plan(plan, opt).ok, 1u);
    const RunRecord r = load_records(opt.out_dir).begin()->second;
    const ojson c = to_json(r)["counts"];
    EXPECT_EQ(c["neurons.smooth"], 50);
    EXPECT_EQ(c["points.smooth"], 50);
    EXPECT_EQ(c["signals.smooth"].get<double>(),
              (48 + c["neurons_removed.smooth"].get<double>()) * 20);
    EXPECT_GE(c["edges.smooth"].get<double>(), 25.0);  // no neuron is left without an edge
    EXPECT_GT(c["clusters.clean"].get<double>(), 0.0);
    EXPECT_LE(c["clusters_checked.clean"], c["clusters.clean"]);
    EXPECT_EQ(c["points_out"], c["points.clean"]);
}

TEST(Runner, KilledSweepCompletesOnRerunWithoutCorruptRecords) {
    TempDir dir;
    const std::string manifest = dir.file("m.json");
    // 2 noise levels x 1 + 8 voxel sizes + 1 + 1 = 22 runs of 60k points each.
    test::write_text(manifest, manifest_text(60000, ", 0.004, 0.005, 0.006, 0.008, 0.012, 0.015"));
    const Plan plan = load_plan(manifest);
    const std::string out = dir.file("out");
    const int pid = test::spawn_command({PCB_CLI, "run", manifest, "--out", out, "--jobs", "1"},
                                        dir.file("log1"));
    // Kill as soon as a few records exist: mid-sweep, possibly mid-write.
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
    size_t seen = 0;
    while (std::chrono::steady_clock::now() < deadline) {
        seen = 0;
        for (const auto& f : test::list_files(runs_dir(out))) seen += !is_atomic_temp_name(f);
        if (seen >= 3) break;
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    kill(pid, SIGKILL);
    int wstatus = 0;
    waitpid(pid, &wstatus, 0);
    ASSERT_TRUE(WIFSIGNALED(wstatus)) << "the sweep ended before it could be killed";
    const auto before = load_records(out);
    ASSERT_GE(before.size(), 3u);
    ASSERT_LT(before.size(), plan.runs.size()) << "the sweep finished before the kill";
    for (const auto& [id, r] : before) EXPECT_TRUE(!r.provenance.is_null()) << id;

    const auto rerun = test::run_command({PCB_CLI, "run", manifest, "--out", out, "--jobs", "2"});
    EXPECT_EQ(rerun.status, 1) << rerun.output;  // only the broken runs fail
    size_t ok_before = 0;
    for (const auto& [id, r] : before) ok_before += r.status == "ok";
    EXPECT_NE(rerun.output.find(std::to_string(ok_before) + " already stored as ok"),
              std::string::npos)
        << rerun.output;
    const auto after = load_records(out);
    EXPECT_EQ(after.size(), plan.runs.size());
    for (const auto& run : plan.runs) {
        ASSERT_TRUE(after.count(run.run_id)) << run.run_id;
        EXPECT_EQ(after.at(run.run_id).status, run.stages[0].label == "broken" ? "failed" : "ok");
    }
    for (const auto& [id, r] : before)  // stored ok records were kept, not run again
        if (r.status == "ok") {
            EXPECT_EQ(to_json(after.at(id)), to_json(r)) << id;
        }
    size_t files = 0;
    for (const auto& f : test::list_files(runs_dir(out))) {
        EXPECT_FALSE(is_atomic_temp_name(f)) << f;
        ++files;
    }
    EXPECT_EQ(files, plan.runs.size());  // no duplicate or stray file
}

}  // namespace
}  // namespace pcb
