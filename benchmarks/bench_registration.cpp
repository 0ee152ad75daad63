// One LiDAR-like pair end to end, the three RANSAC aligners side by side.
// The pair: lidar_street scans 0 and 2 (4 m apart), each reduced to 16k points (0.2 m voxels, then
// random_sample);
// 256 ISS keypoints (fixed count) and FPFH on each view, shared by the three aligners; then
// ransac (ours), ransac_pcl_prerejective and ransac_open3d with their defaults and a 1 m inlier
// threshold. BM_Features times detection + description of both views (the part every aligner
// shares); BM_Align/<aligner> the aligner alone, over several seeds, with the share of seeds
// that register the pair (RTE < 2 m, RRE < 5 deg) and the mean RTE/RRE as counters.
#include <benchmark/benchmark.h>

#include <cmath>

#include "core/hash.hpp"
#include "core/registry.hpp"
#include "metrics/keypoint_select.hpp"

namespace pcb {
namespace {

Params params_of(const std::vector<ParamSpec>& specs, const json& given) {
    return resolve_params(specs, given, "bench_registration");
}

struct Prepared {
    Cloud a, b;
    Keypoints ka, kb;
    Features fa, fb;
    Pose T_ab;
};

Cloud reduced_scan(const std::string& id, Pose& pose) {
    const DatasetInfo& street = *Registry::get().dataset("lidar_street");
    const DatasetItem item = street.make(params_of(street.params, {{"scans", 3}}), id, 1);
    pose = *item.pose;
    // A 0.2 m voxel grid evens out the density (a raw scan is dense near the sensor), then a
    // seeded random subset of 16000 points.
    const MethodInfo& vg = *Registry::get().method("voxel_grid");
    const MethodInfo& rs = *Registry::get().method("random_sample");
    Context ctx{derive_seed(1, id), 1};
    const Cloud even =
        vg.make_cloud_stage(params_of(vg.params, {{"leaf_m", 0.2}}))->apply(item.input, ctx);
    return rs.make_cloud_stage(params_of(rs.params, {{"points", 16000}}))->apply(even, ctx);
}

void features(const Cloud& c, Keypoints& kp, Features& f, uint64_t seed) {
    const MethodInfo& iss = *Registry::get().method("iss");
    const MethodInfo& fpfh = *Registry::get().method("fpfh");
    Context ctx{seed, 1};
    const Keypoints all = iss.make_detector(params_of(iss.params, {{"salient_radius_m", 1.0},
                                                                   {"non_max_radius_m", 0.8}}))
                              ->detect(c, ctx);
    kp = select_fixed_count(all, c, 256, seed).keypoints;
    f = fpfh.make_descriptor(params_of(fpfh.params, {{"radius_m", 2.0}, {"normal_radius_m", 0.9}}))
            ->describe(c, kp, ctx);
}

const Prepared& prepared() {
    static const Prepared p = [] {
        Prepared q;
        Pose pa, pb;
        q.a = reduced_scan("scan_000", pa);
        q.b = reduced_scan("scan_002", pb);
        q.T_ab = pa.inverse() * pb;
        features(q.a, q.ka, q.fa, 1);
        features(q.b, q.kb, q.fb, 2);
        return q;
    }();
    return p;
}

void BM_Detect(benchmark::State& state) {
    const Prepared& p = prepared();
    const MethodInfo& iss = *Registry::get().method("iss");
    const auto detector = iss.make_detector(
        params_of(iss.params, {{"salient_radius_m", 1.0}, {"non_max_radius_m", 0.8}}));
    for (auto _ : state) {
        Context ctx{1, 1};
        benchmark::DoNotOptimize(detector->detect(p.a, ctx).points.data());
    }
}
BENCHMARK(BM_Detect)->Unit(benchmark::kMillisecond);

void BM_Features(benchmark::State& state) {
    const Prepared& p = prepared();
    for (auto _ : state) {
        Keypoints ka, kb;
        Features fa, fb;
        features(p.a, ka, fa, 1);
        features(p.b, kb, fb, 2);
        benchmark::DoNotOptimize(fa.data.data());
    }
    state.counters["points_a"] = static_cast<double>(p.a.size());
    state.counters["keypoints"] = static_cast<double>(p.ka.size());
}
BENCHMARK(BM_Features)->Unit(benchmark::kMillisecond);

void BM_Align(benchmark::State& state, const std::string& name) {
    const Prepared& p = prepared();
    const MethodInfo& info = *Registry::get().method(name);
    const auto aligner = info.make_aligner(params_of(info.params, {{"inlier_threshold_m", 1.0}}));
    const View source{&p.b, &p.kb, &p.fb}, target{&p.a, &p.ka, &p.fa};
    uint64_t seed = 0;
    double ok = 0, rte = 0, rre = 0, iterations = 0;
    for (auto _ : state) {
        Context ctx{++seed, 1};
        const Alignment al = aligner->align(source, target, Pose::Identity(), ctx);
        const double t = (al.T_target_source.translation() - p.T_ab.translation()).norm();
        const Eigen::Matrix3d dR = p.T_ab.linear().transpose() * al.T_target_source.linear();
        const double r = std::acos(std::clamp((dR.trace() - 1) / 2, -1.0, 1.0)) * 180 / M_PI;
        ok += t < 2.0 && r < 5.0, rte += t, rre += r;
        iterations += static_cast<double>(al.ransac_iterations);
    }
    const double n = static_cast<double>(seed);
    state.counters["success"] = ok / n;
    state.counters["rte_m"] = rte / n;
    state.counters["rre_deg"] = rre / n;
    state.counters["iterations"] = iterations / n;
}
BENCHMARK_CAPTURE(BM_Align, ransac, std::string("ransac"))
    ->Unit(benchmark::kMillisecond)
    ->Iterations(20);
BENCHMARK_CAPTURE(BM_Align, ransac_pcl_prerejective, std::string("ransac_pcl_prerejective"))
    ->Unit(benchmark::kMillisecond)
    ->Iterations(20);
BENCHMARK_CAPTURE(BM_Align, ransac_open3d, std::string("ransac_open3d"))
    ->Unit(benchmark::kMillisecond)
    ->Iterations(20);

}  // namespace
}  // namespace pcb

BENCHMARK_MAIN();
