// Stage-output cache (harness/stage_cache): the cache itself (one computation for concurrent
// askers, kept only while another run will ask, errors reach every asker and are not kept, the
// byte budget), and end to end: a sweep over view pairs with a slow counting filter computes the
// filter once per distinct view (a scan shared by two pairs included) with --jobs 1 and 2, and
// every record equals the one computed run by run without the cache.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <map>
#include <thread>

#include "core/error.hpp"
#include "core/random.hpp"
#include "core/registry.hpp"
#include "harness/execute.hpp"
#include "harness/manifest.hpp"
#include "harness/runner.hpp"
#include "harness/stage_cache.hpp"
#include "harness/store.hpp"
#include "test_util.hpp"

namespace pcb {

std::atomic<int> g_slow_calls{0};

namespace {

// Calls in worker processes (isolated runs) are counted in a file the test names: one line per
// call, the method's name.
void log_call(const char* method) {
    if (const char* log = std::getenv("PCB_TEST_CALL_LOG"))
        std::ofstream(log, std::ios::app) << method << "\n";
}

// Seeded jitter that takes 25 ms (so the cache keeps it) and counts its calls.
struct SlowJitter final : CloudStage {
    explicit SlowJitter(const Params&) {}
    Cloud apply(const Cloud& in, Context& ctx) const override {
        if (in.empty()) throw Error("test_slow_jitter: empty input cloud");
        ++g_slow_calls;
        log_call("test_slow_jitter");
        std::this_thread::sleep_for(std::chrono::milliseconds(25));
        auto rng = ctx.rng();
        Cloud out = in;
        for (auto& p : out.points) p += Vec3f::Constant(static_cast<float>(0.01 * normal01(rng)));
        ctx.counts["jittered"] = static_cast<double>(out.size());
        return out;
    }
};
PCB_REGISTER_FILTER("test_slow_jitter", SlowJitter, 1,
                    "tests only: seeded jitter that sleeps 25 ms and counts its calls (also as "
                    "lines appended to $PCB_TEST_CALL_LOG when set)");

// Detectors that take 25 ms and count their calls: one seed-free (every 5th point, response z,
// so ties are impossible), one seeded (responses drawn from the seed).
std::atomic<int> g_seed_free_calls{0}, g_seeded_calls{0};
Keypoints slow_detections(const Cloud& in, std::mt19937_64* rng) {
    if (in.empty())
        throw Error(std::string(rng ? "test_slow_seeded" : "test_slow_seed_free") +
                    ": empty input cloud");
    std::this_thread::sleep_for(std::chrono::milliseconds(25));
    Keypoints kp;
    for (size_t i = 0; i < in.size(); i += 5) {
        kp.points.push_back(in.points[i]);
        kp.source_index.push_back(static_cast<int64_t>(i));
        kp.response.push_back(rng ? static_cast<float>(uniform01(*rng)) : in.points[i].z());
    }
    return kp;
}
struct SlowSeedFree final : Detector {
    static constexpr bool kSeedFree = true;
    explicit SlowSeedFree(const Params&) {}
    Keypoints detect(const Cloud& in, Context& ctx) const override {
        ++g_seed_free_calls;
        log_call("test_slow_seed_free");
        ctx.counts["looked_at"] = static_cast<double>(in.size());
        return slow_detections(in, nullptr);
    }
};
struct SlowSeeded final : Detector {
    explicit SlowSeeded(const Params&) {}
    Keypoints detect(const Cloud& in, Context& ctx) const override {
        ++g_seeded_calls;
        log_call("test_slow_seeded");
        auto rng = ctx.rng();
        return slow_detections(in, &rng);
    }
};
PCB_REGISTER_DETECTOR("test_slow_seed_free", SlowSeedFree, 1,
                      "tests only: every 5th point, response z, 25 ms; declares kSeedFree (calls "
                      "also logged to $PCB_TEST_CALL_LOG)");
PCB_REGISTER_DETECTOR("test_slow_seeded", SlowSeeded, 1,
                      "tests only: every 5th point, seeded random responses, 25 ms");

// A descriptor that takes 25 ms and counts its calls: rows from the keypoint and the seed, NaN
// for every 7th keypoint (so the harness drops some and counts them).
std::atomic<int> g_descriptor_calls{0};
struct SlowDescriptor final : Descriptor {
    explicit SlowDescriptor(const Params&) {}
    Features describe(const Cloud& cloud, const Keypoints& kp, Context& ctx) const override {
        if (cloud.empty()) throw Error("test_slow_descriptor: empty input cloud");
        ++g_descriptor_calls;
        log_call("test_slow_descriptor");
        std::this_thread::sleep_for(std::chrono::milliseconds(25));
        auto rng = ctx.rng();
        Features f{"test_slow_descriptor", 4, {}};
        for (size_t i = 0; i < kp.size(); ++i) {
            const Vec3f& p = kp.points[i];
            const float nan = std::numeric_limits<float>::quiet_NaN();
            f.data.insert(f.data.end(), {p.x(), p.y(), i % 7 == 3 ? nan : p.z(),
                                         static_cast<float>(uniform01(rng))});
        }
        ctx.counts["described"] = static_cast<double>(kp.size());
        return f;
    }
};
PCB_REGISTER_DESCRIPTOR("test_slow_descriptor", SlowDescriptor, 1,
                        "tests only: rows (x, y, z, seeded uniform), NaN z on every 7th keypoint, "
                        "25 ms; counts its calls");

StageOutput slow_output(double seconds) {
    StageOutput o;
    o.cloud.points.assign(10, Vec3f::Zero());
    o.seconds = seconds;
    return o;
}

TEST(StageCache, ComputesOnceForConcurrentAskersAndKeepsWhileNeeded) {
    StageCache cache;
    for (int i = 0; i < 5; ++i) cache.expect("k");
    std::atomic<int> makes{0};
    auto make = [&] {
        ++makes;
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
        return slow_output(0.05);
    };
    std::vector<std::thread> pool;
    std::vector<StageCache::Ptr> got(4);
    for (int t = 0; t < 4; ++t) pool.emplace_back([&, t] { got[t] = cache.get("k", make); });
    for (auto& t : pool) t.join();
    EXPECT_EQ(makes.load(), 1);
    for (const auto& p : got) EXPECT_EQ(p.get(), got[0].get());
    EXPECT_GT(cache.kept_bytes(), 0u);
    for (int i = 0; i < 4; ++i) cache.release("k");
    EXPECT_GT(cache.kept_bytes(), 0u) << "one run still to come";
    EXPECT_EQ(cache.get("k", make).get(), got[0].get());
    cache.release("k");
    EXPECT_EQ(cache.kept_bytes(), 0u) << "nobody left to ask";
    EXPECT_EQ(cache.computed(), 1u);
}

TEST(StageCache, DoesNotKeepCheapErrorsOverBudgetOrLastUse) {
    StageCache cache(1000);
    for (int i = 0; i < 3; ++i) cache.expect("cheap"), cache.expect("big"), cache.expect("bad");
    cache.expect("once");
    int makes = 0;
    cache.get("cheap", [&] { return ++makes, slow_output(0.001); });
    cache.get("cheap", [&] { return ++makes, slow_output(0.001); });
    EXPECT_EQ(makes, 2) << "under 20 ms: recomputed";
    auto big = [&] {
        ++makes;
        StageOutput o = slow_output(1.0);
        o.cloud.points.assign(1000, Vec3f::Zero());  // 12 kB > budget
        return o;
    };
    cache.get("big", big), cache.get("big", big);
    EXPECT_EQ(makes, 4) << "over the budget: recomputed";
    cache.get("once", [&] { return ++makes, slow_output(1.0); });
    EXPECT_EQ(cache.kept_bytes(), 0u) << "the only run that asks: not kept";
    for (int i = 0; i < 2; ++i)
        EXPECT_THROW(cache.get("bad", [&]() -> StageOutput { ++makes, throw Error("boom"); }),
                     Error);
    EXPECT_EQ(makes, 7) << "an error is not kept";
}

Plan plan_in(const test::TempDir& dir, const std::string& text) {
    test::write_text(dir.file("m.json"), text);
    return load_plan(dir.file("m.json"));
}

using test::comparable;

// Every run of the plan executed alone, without a cache: the records to compare against
// (comparable() JSON forms), each asserted ok.
std::vector<ojson> records_without_cache(const Plan& plan) {
    std::vector<ojson> reference;
    for (const auto& r : plan.runs) {
        reference.push_back(comparable(execute_run(plan, r, 1)));
        EXPECT_EQ(reference.back()["status"], "ok") << reference.back().dump();
    }
    return reference;
}

// The plan run with the cache by `jobs` workers (threads, or worker processes sharing the disk
// tier when `isolate`) into a folder of its own: every run ok, every record equal to its
// reference.
void expect_records_with_cache(const Plan& plan, const test::TempDir& dir, int jobs,
                               const std::vector<ojson>& reference, bool isolate = false) {
    RunOptions opt;
    opt.out_dir = dir.file((isolate ? "isolated" : "out") + std::to_string(jobs));
    opt.jobs = jobs;
    opt.isolate = isolate;
    opt.progress = false;
    EXPECT_EQ(run_plan(plan, opt).ok, plan.runs.size());
    const auto stored = load_records(opt.out_dir, false);
    for (size_t i = 0; i < plan.runs.size(); ++i)
        EXPECT_EQ(comparable(stored.at(plan.runs[i].run_id)), reference[i]) << plan.runs[i].run_id;
}

// A seed-free and a seeded test detector swept over the fixed-count parameters (36 runs on 3
// pairs of 4 scans).
const char* const kFixedCountsManifest = R"({"name": "fixed_counts", "seed": 4,
      "dataset": {"generator": "lidar_street", "params": {"scans": 4, "spacing_m": 3.0},
                  "pairs": {"gap": 1}},
      "stages": {
        "voxel": [{"method": "voxel_grid", "params": {"leaf_m": 0.4}}],
        "detector": [{"method": "test_slow_seed_free"}, {"method": "test_slow_seeded"}]
      },
      "sweep": {"detector.keypoints": [4, 16, 5000], "detector.keypoint_order": ["response", "random"]},
      "metrics": ["repeatability", "time_s"]})";

// A sweep over the aligner's parameters with the test descriptor (9 runs on 3 pairs).
const char* const kAlignerSweepManifest = R"({"name": "aligner_sweep", "seed": 6,
      "dataset": {"generator": "lidar_street", "params": {"scans": 4, "spacing_m": 3.0},
                  "pairs": {"gap": 1}},
      "stages": {
        "voxel": [{"method": "voxel_grid", "params": {"leaf_m": 0.4}}],
        "detector": [{"method": "uniform", "params": {"leaf_m": 2.0, "keypoints": 64}}],
        "descriptor": [{"method": "test_slow_descriptor"}],
        "registration": [{"method": "ransac", "params": {"inlier_threshold_m": 1.0}}]
      },
      "sweep": {"registration.max_iterations": [10, 100, 1000]},
      "metrics": ["transform_error", "time_s"]})";

TEST(StageCache, OneComputationPerViewAndTheSameRecords) {
    test::TempDir dir;
    const Plan plan = plan_in(dir, test::kSharedViewsManifest);
    ASSERT_EQ(plan.runs.size(), 12u);
    g_slow_calls = 0;
    const std::vector<ojson> reference = records_without_cache(plan);
    EXPECT_EQ(g_slow_calls.load(), 24) << "without the cache: two views per run";
    for (int jobs : {1, 2}) {
        SCOPED_TRACE(jobs);
        g_slow_calls = 0;
        expect_records_with_cache(plan, dir, jobs, reference);
        EXPECT_EQ(g_slow_calls.load(), 4) << "one per distinct scan";
    }
}

// A seed-free detector swept over the fixed-count parameters detects once per view (the
// detection tier of the cache, before the protocol); a seeded one once per view and setting (its
// seed comes from its whole entry). Every record equals the one computed without the cache.
TEST(StageCache, SeedFreeDetectionsAreSharedAcrossFixedCountSettings) {
    test::TempDir dir;
    const Plan plan = plan_in(dir, kFixedCountsManifest);
    ASSERT_EQ(plan.runs.size(), 36u);  // 3 pairs x 2 detectors x 3 counts x 2 orders
    g_seed_free_calls = 0, g_seeded_calls = 0;
    const std::vector<ojson> reference = records_without_cache(plan);
    EXPECT_EQ(g_seed_free_calls.load(), 36) << "without the cache: two views per run";
    EXPECT_EQ(g_seeded_calls.load(), 36);
    bool padded = false;
    for (const auto& r : reference)
        padded = padded || r["counts"].value("keypoints_padded.detector", 0.0) > 0;
    EXPECT_TRUE(padded) << "5000 keypoints exceed the detections: padding is exercised";
    for (int jobs : {1, 2}) {
        SCOPED_TRACE(jobs);
        g_seed_free_calls = 0, g_seeded_calls = 0;
        expect_records_with_cache(plan, dir, jobs, reference);
        EXPECT_EQ(g_seed_free_calls.load(), 4) << "one per distinct scan";
        EXPECT_EQ(g_seeded_calls.load(), 24) << "one per scan and fixed-count setting";
    }
}

// A sweep over the aligner's parameters describes each view once (the descriptor's output, with
// the keypoints it kept, is cached like a detector's); every record equals the one without it.
TEST(StageCache, DescriptorsAreSharedAcrossAlignerSettings) {
    test::TempDir dir;
    const Plan plan = plan_in(dir, kAlignerSweepManifest);
    ASSERT_EQ(plan.runs.size(), 9u);
    g_descriptor_calls = 0;
    const std::vector<ojson> reference = records_without_cache(plan);
    EXPECT_EQ(g_descriptor_calls.load(), 18);
    for (const auto& r : reference) {
        EXPECT_GT(r["counts"].value("keypoints_dropped.descriptor", 0.0), 0.0) << r.dump();
        EXPECT_GT(r["counts"].value("described.descriptor", 0.0), 0.0) << r.dump();
    }
    for (int jobs : {1, 2}) {
        SCOPED_TRACE(jobs);
        g_descriptor_calls = 0;
        expect_records_with_cache(plan, dir, jobs, reference);
        EXPECT_EQ(g_descriptor_calls.load(), 4) << "one per distinct scan";
    }
}

// The same sharing across worker processes (isolated runs, the CLI's default): detections and
// descriptions go through the disk tier; every record equals the uncached one. One worker
// computes what one process does; two compute each at most once per worker.
TEST(StageCache, IsolatedWorkersShareDetectionsAndDescriptions) {
    test::TempDir dir;
    const std::string calls = dir.file("calls.txt");
    auto count_calls = [&] {
        std::map<std::string, int> n;
        std::ifstream in(calls);
        for (std::string l; std::getline(in, l);) ++n[l];
        std::remove(calls.c_str());
        return n;
    };
    const Plan counts = plan_in(dir, kFixedCountsManifest);
    const Plan aligner = plan_in(dir, kAlignerSweepManifest);
    const std::vector<ojson> counts_ref = records_without_cache(counts);
    const std::vector<ojson> aligner_ref = records_without_cache(aligner);
    setenv("PCB_TEST_CALL_LOG", calls.c_str(), 1);
    count_calls();
    for (int jobs : {1, 2}) {
        SCOPED_TRACE(jobs);
        test::TempDir out, out2;
        expect_records_with_cache(counts, out, jobs, counts_ref, true);
        auto n = count_calls();
        EXPECT_LE(n["test_slow_seed_free"], 4 * jobs) << "one per scan and worker";
        EXPECT_GE(n["test_slow_seed_free"], 4);
        EXPECT_LE(n["test_slow_seeded"], 24 * jobs) << "one per scan, setting and worker";
        EXPECT_GE(n["test_slow_seeded"], 24);
        expect_records_with_cache(aligner, out2, jobs, aligner_ref, true);
        n = count_calls();
        EXPECT_LE(n["test_slow_descriptor"], 4 * jobs) << "one per scan and worker";
        EXPECT_GE(n["test_slow_descriptor"], 4);
    }
    unsetenv("PCB_TEST_CALL_LOG");
}

}  // namespace
}  // namespace pcb
