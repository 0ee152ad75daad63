// Run identity without the metric list: adding a metric to a manifest keeps every run id and
// computes only the new metric for the stored runs — from kept outputs (--keep-outputs) without
// running a stage, else by running the stages again — giving the records a fresh run with every
// metric gives; a baseline made before still matches. Kept outputs round-trip bit for bit and a
// damaged one is detected. Files an external command names enter the run id (content_files).
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "core/error.hpp"
#include "core/fs.hpp"
#include "core/hash.hpp"
#include "core/process.hpp"
#include "harness/collect.hpp"
#include "harness/compare.hpp"
#include "harness/content_files.hpp"
#include "harness/manifest.hpp"
#include "harness/outputs.hpp"
#include "harness/runner.hpp"
#include "harness/store.hpp"
#include "test_util.hpp"

namespace pcb {
namespace {

namespace fs = std::filesystem;
using test::TempDir;

// Lines in the counter file = calls of the counting filter (one per view it ran on).
size_t lines_in(const std::string& path) {
    std::ifstream in(path);
    size_t n = 0;
    for (std::string line; std::getline(in, line);) ++n;
    return n;
}

// Two bunny samples x (a counting external filter copying its input, voxel grid) = 4 runs. The
// external filter appends one line to `counter` per call (after `>>`, so the counter file is not
// a file the command reads: it does not enter the run id).
ojson manifest(const std::string& counter, const ojson& metrics) {
    ojson m = ojson::parse(R"({"name": "rescore_test", "seed": 5,
      "dataset": {"generator": "mesh_sample",
                  "params": {"mesh": "bunny00", "points": 1500, "gt_points": 1500},
                  "grid": {"noise_sigma": [0.0, 0.002]}},
      "stages": {"filter": [
        {"method": "external_filter", "label": "copy",
         "params": {"input_format": "xyz", "output_format": "xyz"}},
        {"method": "voxel_grid_pcl", "params": {"leaf_m": 0.01}}]}})");
    m["stages"]["filter"][0]["params"]["command"] =
        "cp {input} {output} && echo call >> " + shell_quote(counter);
    m["metrics"] = metrics;
    return m;
}

const ojson kFirst = ojson::parse(R"(["chamfer_l1_avg", "points_out"])");
const ojson kMore = ojson::parse(
    R"(["chamfer_l1_avg", "points_out", "hausdorff", {"metric": "fscore", "params": {"tau": 0.005}},
        {"metric": "nuc", "params": {"p": 0.01, "disks": 500}}])");

std::map<std::string, ojson> comparable_records(const std::string& dir) {
    std::map<std::string, ojson> out;  // comparable() JSON forms
    for (const auto& [id, rec] : load_records(dir)) {
        ojson r = test::comparable(rec);
        for (const char* k : {"rescored", "outputs"}) r.erase(k);
        out[id] = r;
    }
    return out;
}

RunOptions options(const std::string& dir, int jobs = 1) {
    RunOptions o;
    o.out_dir = dir;
    o.jobs = jobs;
    o.progress = false;
    return o;
}

class Rescore : public ::testing::TestWithParam<bool> {};  // keep outputs or not

TEST_P(Rescore, AddedMetricsAreComputedForStoredRunsOnly) {
    const bool keep = GetParam();
    TempDir t;
    const std::string counter = t.file("calls.txt");
    const Plan first = make_plan(manifest(counter, kFirst), t.file("m.json"));
    const Plan more = make_plan(manifest(counter, kMore), t.file("m.json"));
    ASSERT_EQ(first.runs.size(), 4u);
    for (size_t i = 0; i < first.runs.size(); ++i)
        EXPECT_EQ(first.runs[i].run_id, more.runs[i].run_id) << "the metrics entered the run id";

    RunOptions opt = options(t.file("out"), 2);
    opt.keep_outputs = keep;
    const RunSummary s1 = run_plan(first, opt);
    ASSERT_EQ(s1.ok, 4u) << to_json(load_records(opt.out_dir).begin()->second).dump(1);
    EXPECT_EQ(lines_in(counter), 2u);  // the external filter ran once per sample
    const auto before = load_records(opt.out_dir);
    const ojson baseline = make_baseline(first, plan_records(first, before));

    const RunSummary s2 = run_plan(more, opt);
    EXPECT_EQ(s2.rescored, 4u);
    EXPECT_EQ(s2.ok, 0u);
    EXPECT_EQ(s2.failed, 0u);
    // From kept outputs no stage runs; without them the external filter runs again.
    EXPECT_EQ(lines_in(counter), keep ? 2u : 4u);
    const auto after = load_records(opt.out_dir);
    for (const auto& [id, r] : after) {
        const RunRecord& old = before.at(id);
        // What the record held is kept as it was, timings included.
        for (const auto& [k, v] : old.metrics) EXPECT_EQ(r.metrics.at(k), v) << k;
        EXPECT_EQ(r.counts, old.counts);
        EXPECT_EQ(r.timings_s.at("filter"), old.timings_s.at("filter"));
        ASSERT_TRUE(!r.rescored.is_null());
        EXPECT_EQ(r.rescored[0]["from"], keep ? "kept outputs" : "stages run again");
        EXPECT_EQ(r.metric_entries.size(), 5u);
        EXPECT_TRUE(r.metrics.contains("hausdorff"));
        EXPECT_TRUE(r.metrics.contains("fscore@0.005"));
        EXPECT_TRUE(r.metrics.contains("nuc@0.01")) << to_json(r)["metrics"].dump();
    }
    // The same records as a fresh run with every metric (timings aside; the same command, so the
    // same run ids).
    RunOptions f = options(t.file("fresh"));
    ASSERT_EQ(run_plan(more, f).ok, 4u);
    const auto a = comparable_records(opt.out_dir), b = comparable_records(f.out_dir);
    ASSERT_EQ(a.size(), b.size());
    for (const auto& [id, r] : a) {
        ASSERT_TRUE(b.count(id)) << id;
        EXPECT_EQ(r.dump(), b.at(id).dump()) << id;
    }
    // A baseline made before the metrics were added still matches: no regression, none missing.
    const CompareResult c = compare_to_baseline(plan_records(more, after), baseline, "b.json");
    EXPECT_EQ(c.regressions, 0u) << c.markdown;
    EXPECT_EQ(c.missing, 0u);
    // Nothing is left to do.
    const RunSummary s3 = run_plan(more, opt);
    EXPECT_EQ(s3.skipped, 4u);
    EXPECT_EQ(s3.rescored + s3.ok, 0u);
}

INSTANTIATE_TEST_SUITE_P(KeepOutputs, Rescore, ::testing::Bool(),
                         [](const auto& info) { return info.param ? "kept" : "rerun"; });

// `pcbench rescore`: only stored ok runs are scored; a run never stored is left to `run`.
TEST(RescoreOnly, RunsNothingNew) {
    TempDir t;
    const std::string counter = t.file("calls.txt");
    ojson m1 = manifest(counter, kFirst);
    m1["dataset"]["grid"]["noise_sigma"] = {0.0};
    RunOptions opt = options(t.file("out"));
    ASSERT_EQ(run_plan(make_plan(m1, t.file("m.json")), opt).ok, 2u);
    opt.rescore_only = true;
    const RunSummary s = run_plan(make_plan(manifest(counter, kMore), t.file("m.json")), opt);
    EXPECT_EQ(s.rescored, 2u);
    EXPECT_EQ(s.unrun, 2u);
    EXPECT_EQ(s.ok, 0u);
    EXPECT_EQ(load_records(opt.out_dir).size(), 2u);
}

// A damaged kept output is detected (its bytes no longer hash to its name) and the run's stages
// run again instead; a missing outputs folder likewise.
TEST(RescoreOutputs, DamagedOutputFallsBackToTheStages) {
    TempDir t;
    const std::string counter = t.file("calls.txt");
    ojson m1 = manifest(counter, kFirst);
    m1["dataset"]["grid"]["noise_sigma"] = {0.0};
    m1["stages"]["filter"].erase(1);
    RunOptions opt = options(t.file("out"));
    opt.keep_outputs = true;
    ASSERT_EQ(run_plan(make_plan(m1, t.file("m.json")), opt).ok, 1u);
    const auto files = test::list_files(outputs_dir(opt.out_dir));
    ASSERT_EQ(files.size(), 1u);  // the filter's output cloud, the only one
    {
        std::fstream f(outputs_dir(opt.out_dir) + "/" + files[0],
                       std::ios::in | std::ios::out | std::ios::binary);
        f.seekp(40);
        f.put('\x7f');
    }
    ojson m2 = m1;
    m2["metrics"] = kMore;
    ASSERT_EQ(run_plan(make_plan(m2, t.file("m.json")), opt).rescored, 1u);
    EXPECT_EQ(lines_in(counter), 2u);
    const RunRecord r = load_records(opt.out_dir).begin()->second;
    EXPECT_EQ(r.rescored[0]["from"], "stages run again");
    EXPECT_NE(r.rescored[0]["why"].get<std::string>().find("damaged"), std::string::npos)
        << r.rescored[0].dump();
}

TEST(RescoreOutputs, CloudsAndKeypointsRoundTripBitForBit) {
    Cloud c;
    c.points = {{1.f, -2.5f, 3e-8f}, {NAN, INFINITY, -0.f}, {7.f, 8.f, 9.f}};
    c.normals = {{0, 0, 1}, {0, 1, 0}, {1, 0, 0}};
    c.colors = {{1, 2, 3}, {4, 5, 6}, {255, 0, 128}};
    c.intensity = {0.5f, -1.f, 1e30f};
    const std::string bytes = encode_cloud(c);
    const Cloud d = decode_cloud(bytes, "x");
    EXPECT_EQ(encode_cloud(d), bytes);
    EXPECT_EQ(std::memcmp(d.points.data(), c.points.data(), 3 * sizeof(Vec3f)), 0);
    EXPECT_EQ(d.colors[2], c.colors[2]);
    Cloud bare;
    bare.points = {{1, 2, 3}};
    EXPECT_FALSE(decode_cloud(encode_cloud(bare), "x").has_normals());
    Keypoints k;
    k.points = {{1, 2, 3}, {4, 5, 6}};
    k.source_index = {7, -1};
    k.response = {0.25f, NAN};
    const Keypoints l = decode_keypoints(encode_keypoints(k), "x");
    EXPECT_EQ(l.source_index, k.source_index);
    EXPECT_EQ(l.response[0], 0.25f);
    EXPECT_TRUE(std::isnan(l.response[1]));
    // Truncated, trailing bytes, another kind: each an error naming the file.
    EXPECT_THROW(decode_cloud(bytes.substr(0, bytes.size() - 1), "x"), Error);
    EXPECT_THROW(decode_cloud(bytes + "z", "x"), Error);
    EXPECT_THROW(decode_keypoints(bytes, "x"), Error);
    try {
        decode_cloud(bytes.substr(0, 20), "outputs/abc.bin");
        FAIL();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("outputs/abc.bin: ends early"), std::string::npos);
    }
}

// ---------------------------------------------------------------------------------------------
// Files named by an external command enter the run id.

TEST(ContentFiles, CommandWordsSkipPlaceholdersAndWrittenFiles) {
    EXPECT_EQ(
        command_words("/usr/bin/python3 'my dir/a.py' {input} {output} --model=m.pt "
                      "--k {k} > log.txt 2>&1 < in.txt; x$HOME"),
        (std::vector<std::string>{"/usr/bin/python3", "my dir/a.py", "m.pt", "--k", "in.txt"}));
    EXPECT_EQ(command_words("sh -c \"cat b.txt\" >>out"),
              (std::vector<std::string>{"sh", "-c", "cat b.txt"}));
}

class ContentFilesRunIds : public test::TempDirTest {
protected:
    // One external detector whose command names `script` (in the manifest's folder), plus the
    // `files` parameter when given.
    std::string id_with(const std::string& script, const std::string& files = "") {
        ojson m = ojson::parse(R"({"name": "cf", "seed": 1,
          "dataset": {"generator": "mesh_sample", "params": {"mesh": "bunny00", "points": 100,
                      "gt_points": 100}},
          "stages": {"filter": [{"method": "external_filter"}]},
          "metrics": ["points_out"]})");
        ojson& p = m["stages"]["filter"][0]["params"];
        p["command"] = "/usr/bin/python3 " + script + " {input} {output}";
        if (!files.empty()) p["files"] = files;
        return make_plan(m, path("m.json"), PlanOrigin{dir_.string(), dir_.string()})
            .runs[0]
            .run_id;
    }
};

TEST_F(ContentFilesRunIds, EditingTheScriptOrAListedFileChangesTheRunId) {
    write_file("a.py", "print(1)\n");
    write_file("data.txt", "1 2 3\n");
    const std::string id1 = id_with("a.py");
    EXPECT_EQ(id_with("a.py"), id1);
    write_file("a.py", "print(2)\n");
    const std::string id2 = id_with("a.py");
    EXPECT_NE(id2, id1);
    write_file("a.py", "print(1)\n");
    EXPECT_EQ(id_with("a.py"), id1);  // content, not time
    // The hash is the file's SHA-256 under the name as written.
    ojson m = ojson::parse(R"({"name": "cf", "dataset": {"generator": "mesh_sample",
        "params": {"mesh": "bunny00", "points": 100, "gt_points": 100}},
        "stages": {"f": [{"method": "external_filter",
                          "params": {"command": "cat a.py {input} > {output}"}}]},
        "metrics": ["points_out"]})");
    const Plan p = make_plan(m, path("m.json"), PlanOrigin{dir_.string(), dir_.string()});
    EXPECT_EQ(p.runs[0].stages[0].files, (json{{"a.py", sha256_hex("print(1)\n")}}));
    // A listed file enters too, and so does its content.
    const std::string with_data = id_with("a.py", "data.txt");
    EXPECT_NE(with_data, id1);
    write_file("data.txt", "4 5 6\n");
    EXPECT_NE(id_with("a.py", "data.txt"), with_data);
    // A listed file that does not exist is a manifest error naming the parameter.
    try {
        id_with("a.py", "data.txt, nope.bin");
        FAIL();
    } catch (const ManifestError& e) {
        EXPECT_NE(std::string(e.what()).find("/stages/filter/0/params/files: 'nope.bin' is not a "
                                             "file"),
                  std::string::npos)
            << e.what();
    }
}

// System programs are outside the repository and the manifest's folder: they do not enter, so
// run ids are equal across machines with other interpreters.
TEST_F(ContentFilesRunIds, SystemProgramsDoNotEnter) {
    write_file("a.py", "print(1)\n");
    ojson m = ojson::parse(R"({"name": "cf", "dataset": {"generator": "mesh_sample",
        "params": {"mesh": "bunny00", "points": 100, "gt_points": 100}},
        "stages": {"f": [{"method": "external_filter",
                          "params": {"command": "/usr/bin/python3 /bin/sh a.py {input} {output}"}}]},
        "metrics": ["points_out"]})");
    const Plan p = make_plan(m, path("m.json"), PlanOrigin{dir_.string(), dir_.string()});
    EXPECT_EQ(p.runs[0].stages[0].files.size(), 1u) << p.runs[0].stages[0].files.dump();
    EXPECT_TRUE(p.runs[0].stages[0].files.contains("a.py"));
}

// The results folder remembers where the manifest's paths resolved (origin.json), so report and
// compare plan the same run ids from another working directory.
TEST_F(ContentFilesRunIds, StoredPlanKeepsItsOrigin) {
    write_file("a.py", "import shutil, sys\nshutil.copy(sys.argv[1], sys.argv[2])\n");
    ojson m = ojson::parse(R"({"name": "cf", "dataset": {"generator": "mesh_sample",
        "params": {"mesh": "bunny00", "points": 100, "gt_points": 100}},
        "stages": {"f": [{"method": "external_filter",
                          "params": {"command": "/usr/bin/python3 a.py {input} {output}",
                                     "output_format": "ply"}}]},
        "metrics": ["points_out"]})");
    write_file("m.json", m.dump());
    const Plan p = load_plan(path("m.json"), PlanOrigin{dir_.string(), dir_.string()});
    ASSERT_EQ(p.runs[0].stages[0].files.size(), 1u);
    save_manifest(path("out"), p);
    // Planned again from this process's working directory (not dir_), the script resolves from
    // the stored origin.
    ASSERT_NE(fs::current_path(), dir_);
    EXPECT_EQ(load_stored_plan(path("out")).runs[0].run_id, p.runs[0].run_id);
}

}  // namespace
}  // namespace pcb
