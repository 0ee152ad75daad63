// lidar_street at full resolution (64 × 2118 rays a scan): the goal is 100 scans in under
// 60 s on the 2-core machine. BM_LidarStreet100 makes every item through the registry, as the
// harness does (the street and its BVH are built by the first item and cached; make() casts
// with every hardware thread). The other benchmarks split the cost: building the street and
// its BVH, and one scan on 1 and 2 threads.
#include <benchmark/benchmark.h>

#include <thread>

#include "core/registry.hpp"
#include "datasets/lidar.hpp"
#include "datasets/street_scene.hpp"

namespace pcb {
namespace {

const DatasetInfo& street() { return *Registry::get().dataset("lidar_street"); }

Params defaults() { return resolve_params(street().params, json::object(), "bench"); }

// Every item of the default lidar_street (100 scans, noise on).
void BM_LidarStreet100(benchmark::State& state) {
    const Params p = defaults();
    const auto ids = street().items(p);
    size_t points = 0;
    for (auto _ : state) {
        points = 0;
        for (const auto& id : ids) {
            const DatasetItem item = street().make(p, id, 1);
            points += item.input.size();
            benchmark::DoNotOptimize(item.input.points.data());
        }
    }
    const auto world = street_world(p);
    state.counters["scans"] = static_cast<double>(ids.size());
    state.counters["points_per_scan"] = static_cast<double>(points) / ids.size();
    state.counters["triangles"] = static_cast<double>(world->scene.mesh.triangles.size());
    state.counters["threads"] = std::max(1u, std::thread::hardware_concurrency());
}
BENCHMARK(BM_LidarStreet100)->Unit(benchmark::kSecond)->Iterations(1);

// Building the default street (scene + Embree BVH), uncached.
void BM_StreetBuild(benchmark::State& state) {
    const StreetLayout layout = street_layout(defaults());
    size_t triangles = 0;
    for (auto _ : state) {
        const Scene s = build_street_scene(layout);
        const RayCaster caster(s.mesh);
        triangles = s.mesh.triangles.size();
        benchmark::DoNotOptimize(&caster);
    }
    state.counters["triangles"] = static_cast<double>(triangles);
}
BENCHMARK(BM_StreetBuild)->Unit(benchmark::kMillisecond);

// One full-resolution scan (the middle of the street) on state.range(0) threads.
void BM_LidarScan(benchmark::State& state) {
    const Params p = defaults();
    const auto world = street_world(p);
    const LidarModel m = street_lidar(p);
    const Pose T = street_scan_pose(p, 50);
    size_t points = 0;
    for (auto _ : state) {
        const Scan s =
            scan_lidar(world->scene, *world->caster, m, T, 1, static_cast<int>(state.range(0)));
        points = s.cloud.size();
        benchmark::DoNotOptimize(s.cloud.points.data());
    }
    state.counters["points"] = static_cast<double>(points);
    state.counters["rays_per_s"] = benchmark::Counter(
        static_cast<double>(m.rays()), benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_LidarScan)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace pcb

BENCHMARK_MAIN();
