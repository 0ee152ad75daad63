// Learned methods on one LiDAR scan: `usip` (the committed models/usip/usip.pt through the
// TorchScript runtime) beside our ISS on the same 16384 points at 1 and 2 threads (the model
// runs on one LibTorch thread, docs/learned.md; `threads` speeds up the normals), and
// `usip_desc` beside PCL's FPFH (the peer without a shared SPFH table) on the same 256
// keypoints. The input: lidar_street scan_000 through a 0.1 m voxel grid, a seeded random subset
// of 16384 points. Counters: points, keypoints; the descriptors also seconds per keypoint.
#include <benchmark/benchmark.h>

#include "core/hash.hpp"
#include "core/random.hpp"
#include "core/registry.hpp"

namespace pcb {
namespace {

Params params_of(const std::string& method, const json& given) {
    return resolve_params(Registry::get().method(method)->params, given, "bench_learned");
}

const Cloud& scan() {
    static const Cloud c = [] {
        const DatasetInfo& street = *Registry::get().dataset("lidar_street");
        const DatasetItem item = street.make(
            resolve_params(street.params, {{"scans", 1}}, "bench_learned"), "scan_000", 1);
        Context ctx{derive_seed(1, "scan_000"), 1};
        const Cloud vox = Registry::get()
                              .method("voxel_grid")
                              ->make_cloud_stage(params_of("voxel_grid", {{"leaf_m", 0.1}}))
                              ->apply(item.input, ctx);
        std::mt19937_64 rng(7);
        Cloud out;
        for (const size_t i : random_subset_indices(vox.size(), 16384, rng))
            out.points.push_back(vox.points[i]);
        return out;
    }();
    return c;
}

void detect(benchmark::State& state, const std::string& method, const json& given) {
    const auto det = Registry::get().method(method)->make_detector(params_of(method, given));
    Context ctx{1, static_cast<int>(state.range(0))};
    size_t found = 0;
    for (auto _ : state) found = det->detect(scan(), ctx).size();
    state.counters["points"] = static_cast<double>(scan().size());
    state.counters["keypoints"] = static_cast<double>(found);
}

void BM_Usip(benchmark::State& state) { detect(state, "usip", {{"points", 16384}}); }
void BM_Iss(benchmark::State& state) {
    detect(state, "iss",
           {{"salient_radius_m", 1.0}, {"non_max_radius_m", 0.01}, {"min_neighbors", 1}});
}

// 256 seeded random points of the scan as keypoints.
Keypoints keypoints() {
    std::mt19937_64 rng(3);
    Keypoints kp;
    for (const size_t i : random_subset_indices(scan().size(), 256, rng)) {
        kp.points.push_back(scan().points[i]);
        kp.source_index.push_back(static_cast<int64_t>(i));
        kp.response.push_back(0.f);
    }
    return kp;
}

void describe(benchmark::State& state, const std::string& method, const json& given) {
    const auto desc = Registry::get().method(method)->make_descriptor(params_of(method, given));
    const Keypoints kp = keypoints();
    Context ctx{1, static_cast<int>(state.range(0))};
    for (auto _ : state) benchmark::DoNotOptimize(desc->describe(scan(), kp, ctx));
    state.counters["keypoints"] = static_cast<double>(kp.size());
    state.counters["s_per_keypoint"] = benchmark::Counter(
        static_cast<double>(kp.size()),
        benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}

void BM_UsipDesc(benchmark::State& state) { describe(state, "usip_desc", json::object()); }
void BM_FpfhPcl(benchmark::State& state) {
    describe(state, "fpfh_pcl", {{"radius_m", 1.0}, {"normal_radius_m", 0.9}});
}

BENCHMARK(BM_Usip)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Iss)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_UsipDesc)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_FpfhPcl)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace pcb

BENCHMARK_MAIN();
