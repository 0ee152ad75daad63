// Harris3D at papers/000's keypoint radii (0.05 and 0.1 m) on one raw 640x480 room_scan view
// (~300k points, PCL normals at 0.1 m carried by the cloud): ours (kernels/harris: grid
// neighbours, no sorted lists) beside PCL's HarrisKeypoint3D (`harris3d_pcl`, through its
// adapter: the cloud conversion is ~1 % of its time) at the same thread count, one response with
// non-maximum suppression per call. BM_Harris_Ours_ThreeResponses is what a reproduction pays per
// view and radius for Harris, Tomasi and Noble: one covariance pass shared (the adapter's memo),
// three responses and suppressions. Each reports the process CPU time (counter cpu_s) beside the
// wall time, since the machine may be shared.
#include <benchmark/benchmark.h>

#include "benchmarks/bench_util.hpp"
#include "core/registry.hpp"
#include "kernels/harris/harris_kernel.hpp"
#include "methods/common/normals.hpp"

namespace {

const pcb::Cloud& view() {
    static const pcb::Cloud c = [] {
        pcb::Cloud v = pcb::bench::raw_room_view();
        v.normals = pcb::estimate_normals(v, pcb::NormalOptions{0.1}, 2);
        return v;
    }();
    return c;
}

size_t ours(double r, int threads, std::initializer_list<pcb::harris::Response> which) {
    const pcb::harris::Surface s(view().points, view().normals, r, threads);
    size_t found = 0;
    for (const auto w : which) found += s.local_maxima(s.response(w), 0.0f, threads).size();
    return found;
}

double radius(const benchmark::State& state) { return double(state.range(1)) / 100.0; }

void BM_Harris_Ours(benchmark::State& state) {
    const int threads = static_cast<int>(state.range(0));
    view();
    double cpu = 0;
    for (auto _ : state) {
        const double t0 = pcb::bench::cpu_seconds();
        benchmark::DoNotOptimize(ours(radius(state), threads, {pcb::harris::Response::harris}));
        cpu += pcb::bench::cpu_seconds() - t0;
    }
    state.counters["points"] = double(view().size());
    state.counters["cpu_s"] = cpu / double(state.iterations());
}

void BM_Harris_Ours_ThreeResponses(benchmark::State& state) {
    const int threads = static_cast<int>(state.range(0));
    view();
    double cpu = 0;
    for (auto _ : state) {
        const double t0 = pcb::bench::cpu_seconds();
        benchmark::DoNotOptimize(ours(radius(state), threads,
                                      {pcb::harris::Response::harris, pcb::harris::Response::tomasi,
                                       pcb::harris::Response::noble}));
        cpu += pcb::bench::cpu_seconds() - t0;
    }
    state.counters["cpu_s"] = cpu / double(state.iterations());
}

void BM_Harris_Pcl(benchmark::State& state) {
    const int threads = static_cast<int>(state.range(0));
    view();
    const pcb::MethodInfo& info = *pcb::Registry::get().method("harris3d_pcl");
    const auto detector = info.make_detector(pcb::resolve_params(
        info.params, {{"radius_m", radius(state)}, {"threshold", 0.0}}, "bench"));
    pcb::Context ctx;
    ctx.threads = threads;
    double cpu = 0;
    for (auto _ : state) {
        const double t0 = pcb::bench::cpu_seconds();
        benchmark::DoNotOptimize(detector->detect(view(), ctx));
        cpu += pcb::bench::cpu_seconds() - t0;
    }
    state.counters["points"] = double(view().size());
    state.counters["cpu_s"] = cpu / double(state.iterations());
}

// Arguments: threads, radius in cm.
BENCHMARK(BM_Harris_Ours)
    ->Args({1, 5})
    ->Args({1, 10})
    ->Args({2, 10})
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_Harris_Ours_ThreeResponses)
    ->Args({1, 5})
    ->Args({1, 10})
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_Harris_Pcl)
    ->Args({1, 5})
    ->Args({1, 10})
    ->Args({2, 10})
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
