// The runner's stage chain end to end (harness/pipeline.hpp): cloud stages -> detector (fixed
// count) -> descriptor -> aligners on pairs of LiDAR views, scored against the pairs' ground truth.
#include <gtest/gtest.h>

#include <map>
#include <set>

#include "harness/manifest.hpp"
#include "harness/runner.hpp"
#include "harness/store.hpp"
#include "test_util.hpp"

namespace pcb {
namespace {

using test::TempDir;

// 8 lidar_street scans 2 m apart, the pairs within 6 m (13 with the jitter), 0.3 m voxels, 256 ISS
// keypoints, FPFH, then `registration` (a JSON list of aligner entries) and optional `refine`.
std::string registration_manifest(const std::string& registration, const std::string& refine) {
    return R"({"name": "pipeline", "seed": 4,
      "dataset": {"generator": "lidar_street", "params": {"scans": 8},
                  "pairs": {"max_distance_m": 6}},
      "stages": {
        "pre": [{"method": "voxel_grid", "params": {"leaf_m": 0.3}}],
        "detector": [{"method": "iss", "params": {"salient_radius_m": 1.0,
                                                  "non_max_radius_m": 0.8, "keypoints": 256}}],
        "descriptor": [{"method": "fpfh", "params": {"radius_m": 2.0, "normal_radius_m": 0.9}}],
        "registration": )" +
           registration + (refine.empty() ? "" : R"(, "refine": )" + refine) + R"(},
      "metrics": [{"metric": "transform_error",
                   "params": {"trans_threshold_m": 2.0, "rot_threshold_deg": 5.0}},
                  "rms_deviation_m", "inlier_ratio", "ransac_iterations"]})";
}

std::map<std::string, RunRecord> run_manifest(const TempDir& dir, const std::string& text) {
    test::write_text(dir.file("m.json"), text);
    const Plan plan = load_plan(dir.file("m.json"));
    RunOptions opt;
    opt.out_dir = dir.file("out");
    opt.jobs = 2;
    opt.progress = false;
    run_plan(plan, opt);
    return load_records(opt.out_dir);
}

// A small street: ISS + FPFH + ransac registers at least 90% of the pairs,
// and every record carries the chain's counts.
TEST(Pipeline, IssFpfhRansacRegistersLidarPairs) {
    TempDir dir;
    const auto records = run_manifest(dir, registration_manifest(R"([{"method": "ransac"}])", ""));
    ASSERT_GE(records.size(), 10u);
    size_t ok = 0;
    for (const auto& [id, r] : records) {
        ASSERT_EQ(r.status, "ok") << r.error.value_or("");
        const ojson c = to_json(r)["counts"];
        EXPECT_EQ(c["keypoints.detector"], 256);
        EXPECT_EQ(c["keypoints_b.detector"], 256);
        EXPECT_GE(c["keypoints_detected.detector"].get<double>(), 256.0);
        EXPECT_TRUE(c.contains("keypoints_dropped.descriptor"));
        EXPECT_EQ(c["correspondences.registration"].get<double>() +
                      c["keypoints_dropped_b.descriptor"].get<double>(),
                  256.0);  // one 1-NN match per described source keypoint
        const ojson m = to_json(r)["metrics"];
        EXPECT_GE(m["ransac_iterations"].get<double>(), 10.0);
        EXPECT_GT(m["inlier_ratio"].get<double>(), 0.0);
        EXPECT_LE(m["inlier_ratio"].get<double>(), 1.0);
        ok += m["success"].get<double>() > 0 ? 1 : 0;
    }
    EXPECT_GE(10 * ok, 9 * records.size()) << ok << " of " << records.size() << " pairs registered";
}

// keypoint_padding false makes `keypoints` a cap: a detector that finds fewer keeps only its own
// detections (no random padding), one that finds more is cut to the strongest; the default pads.
TEST(Pipeline, KeypointPaddingFalseCapsInsteadOfPadding) {
    for (const bool pad : {true, false}) {
        SCOPED_TRACE(pad);
        TempDir dir;
        std::string m = registration_manifest(R"([{"method": "ransac"}])", "");
        // ISS with strict NMS finds a few hundred per scan: ask for more than it finds.
        const std::string from = R"("keypoints": 256)";
        m.replace(
            m.find(from), from.size(),
            std::string(R"("keypoints": 5000, "keypoint_padding": )") + (pad ? "true" : "false"));
        const auto records = run_manifest(dir, m);
        ASSERT_FALSE(records.empty());
        for (const auto& [id, r] : records) {
            ASSERT_EQ(r.status, "ok") << r.error.value_or("");
            const ojson c = to_json(r)["counts"];
            const double detected = c["keypoints_detected.detector"].get<double>();
            ASSERT_LT(detected, 5000.0);
            if (pad) {
                EXPECT_EQ(c["keypoints.detector"], 5000);
                EXPECT_EQ(c["keypoints_padded.detector"].get<double>(), 5000.0 - detected);
            } else {
                EXPECT_EQ(c["keypoints.detector"].get<double>(), detected);
                EXPECT_EQ(c["keypoints_padded.detector"], 0);
            }
        }
    }
}

// ICP after RANSAC starts from RANSAC's answer: the chain is at least as accurate on every pair
// that RANSAC got right (ICP converges in the basin RANSAC lands in).
TEST(Pipeline, IcpRefinesTheRansacAnswer) {
    TempDir a, b;
    const auto coarse = run_manifest(a, registration_manifest(R"([{"method": "ransac"}])", ""));
    const auto refined = run_manifest(
        b, registration_manifest(
               R"([{"method": "ransac"}])",
               R"([{"method": "icp", "params": {"max_correspondence_distance_m": 1.0}}])"));
    ASSERT_EQ(coarse.size(), refined.size());
    double rte_coarse = 0, rte_refined = 0;
    for (const auto& [id, r] : refined) {
        ASSERT_EQ(r.status, "ok") << r.error.value_or("");
        const std::string item = r.axes["dataset.item"];
        for (const auto& [cid, c] : coarse)
            if (c.axes["dataset.item"] == item && c.metrics.at("success") > 0) {
                rte_coarse += c.metrics.at("rte_m");
                rte_refined += r.metrics.at("rte_m");
            }
    }
    EXPECT_GT(rte_coarse, 0.0);
    EXPECT_LT(rte_refined, 0.5 * rte_coarse) << "summed RTE over RANSAC's successful pairs";
}

// A stage's seed depends on the data and the stages up to it: two runs that differ only in the
// detector keep the same random subset (same Chamfer distance, bit for bit); another subset
// ratio gives another one.
TEST(Pipeline, LaterStagesDoNotChangeEarlierOutputs) {
    TempDir dir;
    const auto records = run_manifest(dir, R"({"name": "prefix", "seed": 9,
      "dataset": {"generator": "mesh_sample", "params": {"mesh": "bunny00", "points": 3000}},
      "stages": {"pre": [{"method": "random_sample", "grid": {"ratio": [0.3, 0.31]}}],
                 "kp": [{"method": "random", "params": {"count": 20}},
                        {"method": "uniform", "params": {"leaf_m": 0.05}}]},
      "metrics": ["chamfer_l1_avg"]})");
    ASSERT_EQ(records.size(), 4u);
    std::map<double, std::set<double>> chamfer_by_ratio;
    for (const auto& [id, r] : records) {
        ASSERT_EQ(r.status, "ok") << r.error.value_or("");
        chamfer_by_ratio[r.axes["pre.ratio"].get<double>()].insert(r.metrics.at("chamfer_l1_avg"));
    }
    ASSERT_EQ(chamfer_by_ratio.size(), 2u);
    for (const auto& [ratio, values] : chamfer_by_ratio) EXPECT_EQ(values.size(), 1u) << ratio;
    EXPECT_NE(*chamfer_by_ratio[0.3].begin(), *chamfer_by_ratio[0.31].begin());
}

TEST(Pipeline, AnAlignerWithoutPairsFailsTheRunClearly) {
    TempDir dir;
    const auto records = run_manifest(dir, R"({"name": "nopairs",
      "dataset": {"generator": "mesh_sample", "params": {"mesh": "bunny00", "points": 2000}},
      "stages": {"kp": [{"method": "random", "params": {"count": 50}}],
                 "d": [{"method": "fpfh", "params": {"radius_m": 0.05}}],
                 "reg": [{"method": "ransac"}]},
      "metrics": ["points_out"]})");
    ASSERT_EQ(records.size(), 1u);
    const RunRecord& r = records.begin()->second;
    EXPECT_EQ(r.status, "failed");
    EXPECT_NE(r.error.value_or("").find("needs pairs of views"), std::string::npos)
        << r.error.value_or("");
}

}  // namespace
}  // namespace pcb
