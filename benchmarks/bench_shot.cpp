// SHOT and SHOTRGB at r = 0.2 m (papers/000's descriptor radius) on one raw 640x480 room_scan view
// (~300k points, coloured, PCL normals at 0.1 m as gng_keypoints computes them) at N seeded random
// surface points: ours (`shot`, `shot_color`: kernels/shot, through the adapter; the view is nudged
// before every call so that its memoised surface is rebuilt, as on a new view) beside PCL's
// SHOTEstimationOMP / SHOTColorEstimationOMP (`shot_pcl`, `shot_color_pcl`) at the same thread
// count. BM_Shot_Shared: the 8 keypoint sets of one gng_keypoints view described in a row
// (the surface built once). The agreement with PCL (largest value difference per row) is reported
// as counters of the PCL runs.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "benchmarks/bench_util.hpp"
#include "core/registry.hpp"
#include "methods/common/normals.hpp"

namespace {

pcb::Cloud& view() {
    static pcb::Cloud c = [] {
        const pcb::DatasetInfo& room = *pcb::Registry::get().dataset("room_scan");
        const pcb::Params p = pcb::resolve_params(room.params, {{"image_scale", 1.0}}, "bench");
        pcb::Cloud v = room.make(p, room.items(p).front(), 1).input;
        v.normals = pcb::estimate_normals(v, pcb::NormalOptions{0.1}, 2);
        return v;
    }();
    return c;
}

uint64_t nudges = 0;
void nudge() { view().points[0].x() += 1e-6f * static_cast<float>(++nudges); }

// (point 0 is the one nudge() moves: never a keypoint)
pcb::Keypoints keypoints(size_t n, uint64_t seed) {
    return pcb::bench::random_surface_keypoints(view(), n, seed, 1);
}

pcb::Features describe(const std::string& method, const pcb::Keypoints& kp, int threads) {
    const pcb::MethodInfo& info = *pcb::Registry::get().method(method);
    pcb::Context ctx;
    ctx.threads = threads;
    return info.make_descriptor(pcb::resolve_params(info.params, {{"radius_m", 0.2}}, "bench"))
        ->describe(view(), kp, ctx);
}

const char* name(int colour, bool pcl) {
    return colour ? (pcl ? "shot_color_pcl" : "shot_color") : (pcl ? "shot_pcl" : "shot");
}

// Args: keypoints, threads, colour (0/1).
void BM_Shot_Ours(benchmark::State& state) {
    const auto kp = keypoints(static_cast<size_t>(state.range(0)), 1);
    for (auto _ : state) {
        state.PauseTiming();
        nudge();
        state.ResumeTiming();
        benchmark::DoNotOptimize(
            describe(name(int(state.range(2)), false), kp, int(state.range(1))));
    }
}

void BM_Shot_Pcl(benchmark::State& state) {
    const auto kp = keypoints(static_cast<size_t>(state.range(0)), 1);
    const int colour = int(state.range(2));
    pcb::Features pcl;
    for (auto _ : state) pcl = describe(name(colour, true), kp, int(state.range(1)));
    const pcb::Features ours = describe(name(colour, false), kp, 2);
    size_t within = 0, rows = 0;
    double worst = 0;
    for (size_t r = 0; r < kp.size(); ++r) {
        if (std::isnan(pcl.row(r)[0]) || std::isnan(ours.row(r)[0])) continue;
        double d = 0;
        for (int b = 0; b < pcl.dim; ++b)
            d = std::max(d, double(std::fabs(ours.row(r)[b] - pcl.row(r)[b])));
        ++rows;
        within += d <= 1e-3;
        worst = std::max(worst, d);
    }
    state.counters["rows"] = double(rows);
    state.counters["within_1e-3"] = double(within) / double(std::max<size_t>(rows, 1));
    state.counters["max_diff"] = worst;
}

void BM_Shot_Shared(benchmark::State& state) {
    std::vector<pcb::Keypoints> sets;
    for (uint64_t s = 0; s < 8; ++s) sets.push_back(keypoints(size_t(state.range(0)), 100 + s));
    for (auto _ : state) {
        state.PauseTiming();
        nudge();
        state.ResumeTiming();
        for (const auto& kp : sets)
            benchmark::DoNotOptimize(describe(name(int(state.range(1)), false), kp, 1));
    }
}

// keypoints, threads, colour: SHOT at 1 thread, SHOTRGB at 1 and 2 threads.
void shot_args(benchmark::internal::Benchmark* b) {
    b->Args({1000, 1, 0})->Args({1000, 1, 1})->Args({1000, 2, 1});
    b->Iterations(1)->Unit(benchmark::kMillisecond)->UseRealTime();
}
BENCHMARK(BM_Shot_Ours)->Apply(shot_args);
BENCHMARK(BM_Shot_Pcl)->Apply(shot_args);
BENCHMARK(BM_Shot_Shared)
    ->Args({1000, 1})
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
