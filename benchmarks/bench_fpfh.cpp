// FPFH at r = 0.2 m (papers/000's descriptor radius) on one raw 640x480 room_scan view (~300k
// points, PCL normals at 0.1 m as gng_keypoints computes them), at N seeded random surface
// points: ours (kernels/fpfh: a fresh SPFH table per call, so nothing is shared between
// iterations) beside PCL's FPFHEstimationOMP (`fpfh_pcl`, through its adapter) at the same
// thread count. BM_Fpfh_Shared: 8 calls on the view with 8 different keypoint sets (the 8
// detectors of one gng_keypoints view) through the `fpfh` adapter, whose SPFHs are shared.
// The agreement with PCL (largest bin difference per histogram) is reported as counters of
// BM_Fpfh_Pcl. PCL's call at 1000 keypoints takes tens of minutes: run it with a filter.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "benchmarks/bench_util.hpp"
#include "core/registry.hpp"
#include "kernels/fpfh/fpfh_kernel.hpp"
#include "methods/common/normals.hpp"

namespace {

const pcb::Cloud& view() {
    static const pcb::Cloud c = [] {
        const pcb::DatasetInfo& room = *pcb::Registry::get().dataset("room_scan");
        const pcb::Params p = pcb::resolve_params(room.params, {{"image_scale", 1.0}}, "bench");
        pcb::Cloud v = room.make(p, room.items(p).front(), 1).input;
        v.normals = pcb::estimate_normals(v, pcb::NormalOptions{0.1}, 2);
        return v;
    }();
    return c;
}

// n keypoints at surface points with a defined normal, drawn with `seed`.
pcb::Keypoints keypoints(size_t n, uint64_t seed) {
    return pcb::bench::random_surface_keypoints(view(), n, seed, 0);
}

pcb::Features describe(const std::string& method, const pcb::Keypoints& kp, int threads) {
    const pcb::MethodInfo& info = *pcb::Registry::get().method(method);
    pcb::Context ctx;
    ctx.threads = threads;
    return info.make_descriptor(pcb::resolve_params(info.params, {{"radius_m", 0.2}}, "bench"))
        ->describe(view(), kp, ctx);
}

double last_spfh = 0, last_pairs = 0;

// Ours without the shared table: the adapter's surface (unit normals), a fresh table.
std::vector<float> ours_fresh(const pcb::Keypoints& kp, int threads) {
    const pcb::Cloud& c = view();
    std::vector<pcb::Vec3f> pts, nrm;
    for (size_t i = 0; i < c.size(); ++i) {
        const float n = c.normals[i].norm();
        if (!c.points[i].allFinite() || !c.normals[i].allFinite() || !(n > 0)) continue;
        pts.push_back(c.points[i]);
        nrm.push_back(c.normals[i] / n);
    }
    pcb::fpfh::SpfhTable table(pts, nrm, 0.2);
    auto out = pcb::fpfh::describe(table, kp.points, threads);
    last_spfh = double(table.computed()), last_pairs = double(table.pairs());
    return out;
}

void BM_Fpfh_Ours(benchmark::State& state) {
    const auto kp = keypoints(static_cast<size_t>(state.range(0)), 1);
    for (auto _ : state) benchmark::DoNotOptimize(ours_fresh(kp, static_cast<int>(state.range(1))));
    state.counters["spfh"] = last_spfh;
    state.counters["pairs"] = last_pairs;
}

// PCL's time, then the agreement of ours with it on the same keypoints (largest bin difference
// of each histogram) as counters.
void BM_Fpfh_Pcl(benchmark::State& state) {
    const auto kp = keypoints(static_cast<size_t>(state.range(0)), 1);
    pcb::Features pcl;
    for (auto _ : state) pcl = describe("fpfh_pcl", kp, static_cast<int>(state.range(1)));
    const std::vector<float> ours = ours_fresh(kp, 2);
    size_t within = 0, rows = 0;
    double worst = 0;
    for (size_t r = 0; r < kp.size(); ++r) {
        double d = 0;
        bool nan = false;
        for (size_t b = 0; b < 33; ++b) {
            const float a = ours[r * 33 + b], p = pcl.data[r * 33 + b];
            nan = nan || std::isnan(p);
            d = std::max(d, double(std::fabs(a - p)));
        }
        if (nan) continue;
        ++rows;
        within += d <= 1e-3;
        worst = std::max(worst, d);
    }
    state.counters["rows"] = double(rows);
    state.counters["within_1e-3"] = double(within) / double(std::max<size_t>(rows, 1));
    state.counters["max_bin_diff"] = worst;
}

void BM_Fpfh_Shared(benchmark::State& state) {
    const auto n = static_cast<size_t>(state.range(0));
    std::vector<pcb::Keypoints> sets;
    for (uint64_t s = 0; s < 8; ++s) sets.push_back(keypoints(n, 100 + s));
    uint64_t round = 0;
    for (auto _ : state) {
        // A different view each iteration would be fairer still; the memo is keyed by content,
        // so a one-point nudge makes the view new to it.
        state.PauseTiming();
        pcb::Cloud& c = const_cast<pcb::Cloud&>(view());
        c.points[0].x() += 1e-6f * static_cast<float>(++round);
        state.ResumeTiming();
        for (const auto& kp : sets) benchmark::DoNotOptimize(describe("fpfh", kp, 1));
    }
}

BENCHMARK(BM_Fpfh_Ours)
    ->Args({10, 1})
    ->Args({100, 1})
    ->Args({1000, 1})
    ->Args({1000, 2})
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_Fpfh_Pcl)
    ->Args({10, 1})
    ->Args({100, 1})
    ->Args({1000, 1})
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_Fpfh_Shared)->Arg(1000)->Iterations(1)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
