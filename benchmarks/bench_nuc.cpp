// NUC (docs/metrics.md "NUC"): the Euclidean `nuc` and the exact geodesic `nuc_geodesic` through
// the registry, as a run computes them (a fresh metric cache each iteration, so the projection of P
// onto the mesh is part of the time). Input: 8192 area-uniform points on CGAL's fandisk mesh
// normalised to the unit sphere, D = 9000 disks, p = 0.002 / 0.004 / 0.006, one thread.
#include <benchmark/benchmark.h>

#include <chrono>

#include "core/registry.hpp"
#include "datasets/catalogue.hpp"
#include "datasets/sampling.hpp"
#include "metrics/cache.hpp"

namespace {

struct Input {
    pcb::Mesh mesh;
    pcb::Cloud pred;
};

const Input& input() {
    static const Input in = [] {
        Input out;
        out.mesh = *pcb::catalogue_mesh("fandisk");
        pcb::Vec3d c;
        double r;
        pcb::bounding_sphere(out.mesh.vertices, c, r);
        for (auto& v : out.mesh.vertices) v = ((v.cast<double>() - c) / r).cast<float>();
        std::mt19937_64 rng(1);
        out.pred = pcb::sample_surface_uniform(out.mesh, 8192, rng, false);
        return out;
    }();
    return in;
}

// state.range(0): p in thousandths; state.range(1): disks.
void run_metric(benchmark::State& state, const char* name) {
    const Input& in = input();
    const pcb::MetricInfo* m = pcb::Registry::get().metric(name);
    if (!m) {
        state.SkipWithError("metric not registered");
        return;
    }
    const double p = static_cast<double>(state.range(0)) / 1000.0;
    const pcb::Params params =
        pcb::resolve_params(m->params, {{"p", p}, {"disks", state.range(1)}}, "bench");
    std::map<std::string, double> values;
    const auto start = std::chrono::steady_clock::now();
    for (auto _ : state) {
        pcb::MetricInput mi;
        mi.pred = &in.pred, mi.mesh = &in.mesh, mi.seed = 1;
        mi.cache = pcb::make_metric_cache();
        values = m->compute(mi, params);
    }
    state.counters["nuc"] = values.empty() ? -1.0 : values.begin()->second;
    state.counters["disks"] = static_cast<double>(state.range(1));
    const std::chrono::duration<double, std::micro> elapsed =
        std::chrono::steady_clock::now() - start;
    state.counters["us_per_disk"] =
        elapsed.count() / static_cast<double>(state.iterations() * state.range(1));
}

void BM_Nuc(benchmark::State& state) { run_metric(state, "nuc"); }
void BM_NucGeodesic(benchmark::State& state) { run_metric(state, "nuc_geodesic"); }

BENCHMARK(BM_Nuc)->Args({2, 9000})->Args({4, 9000})->Args({6, 9000})->Unit(benchmark::kMillisecond);
BENCHMARK(BM_NucGeodesic)
    ->Args({2, 9000})
    ->Args({4, 9000})
    ->Args({6, 9000})
    ->Unit(benchmark::kSecond)
    ->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
