// Normals at r = 0.1 m (papers/000's normal radius) on one raw 640x480 room_scan view (~300k
// points): ours (kernels/normals: grid neighbours, no sorted lists) beside PCL's
// NormalEstimationOMP (methods/common/normals.hpp, what `normals_pcl` runs) at the same thread
// count. Each reports the process CPU time of the call (all threads: counter cpu_s) beside the
// wall time, since the machine may be shared. BM_Normals_Pcl also reports the agreement of ours
// with PCL's normals on the whole view: the fraction within 1e-5 rad and the largest angle.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>

#include "benchmarks/bench_util.hpp"
#include "core/registry.hpp"
#include "kernels/normals/normals_kernel.hpp"
#include "methods/common/normals.hpp"

namespace {

using pcb::bench::cpu_seconds;

const pcb::Cloud& view() { return pcb::bench::raw_room_view(); }

std::vector<pcb::Vec3f> ours(int threads) {
    return pcb::normals::estimate(view().points, 0.1, pcb::Vec3f::Zero(), threads).normals;
}

void BM_Normals_Ours(benchmark::State& state) {
    const int threads = static_cast<int>(state.range(0));
    view();
    double cpu = 0;
    for (auto _ : state) {
        const double t0 = cpu_seconds();
        benchmark::DoNotOptimize(ours(threads));
        cpu += cpu_seconds() - t0;
    }
    state.counters["points"] = double(view().size());
    state.counters["cpu_s"] = cpu / double(state.iterations());
}

void BM_Normals_Pcl(benchmark::State& state) {
    const int threads = static_cast<int>(state.range(0));
    view();
    std::vector<pcb::Vec3f> pcl;
    double cpu = 0;
    for (auto _ : state) {
        const double t0 = cpu_seconds();
        pcl = pcb::estimate_normals(view(), pcb::NormalOptions{0.1}, threads);
        cpu += cpu_seconds() - t0;
    }
    state.counters["points"] = double(view().size());
    state.counters["cpu_s"] = cpu / double(state.iterations());
    const std::vector<pcb::Vec3f> o = ours(2);
    size_t defined = 0, within = 0, nan_mismatch = 0;
    double worst = 0;
    for (size_t i = 0; i < o.size(); ++i) {
        const bool a = o[i].allFinite(), b = pcl[i].allFinite();
        nan_mismatch += a != b;
        if (!a || !b) continue;
        ++defined;
        const pcb::Vec3d x = o[i].cast<double>(), y = pcl[i].cast<double>();
        const double e = std::atan2(x.cross(y).norm(), x.dot(y));
        within += e <= 1e-5;
        worst = std::max(worst, e);
    }
    state.counters["defined"] = double(defined);
    state.counters["nan_mismatch"] = double(nan_mismatch);
    state.counters["within_1e-5"] = double(within) / double(std::max<size_t>(defined, 1));
    state.counters["max_angle"] = worst;
}

BENCHMARK(BM_Normals_Ours)
    ->Arg(1)
    ->Arg(2)
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_Normals_Pcl)
    ->Arg(1)
    ->Arg(2)
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
