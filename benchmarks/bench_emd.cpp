// EMD: our auction (metrics/emd.hpp, certified gap <= 1e-6 of the mean) beside an exact
// Hungarian / Jonker-Volgenant-style shortest augmenting path solver on the same cost matrix
// (tests/hungarian.hpp, the brute-force twin of the tests). Points: two independent uniform
// samples of CGAL's fandisk mesh normalised to the unit sphere.
#include <benchmark/benchmark.h>

#include "datasets/catalogue.hpp"
#include "datasets/sampling.hpp"
#include "metrics/emd.hpp"
#include "tests/hungarian.hpp"

namespace {

std::pair<std::vector<pcb::Vec3f>, std::vector<pcb::Vec3f>> sets(size_t n) {
    pcb::Mesh mesh = *pcb::catalogue_mesh("fandisk");
    pcb::Vec3d c;
    double r;
    pcb::bounding_sphere(mesh.vertices, c, r);
    for (auto& v : mesh.vertices) v = ((v.cast<double>() - c) / r).cast<float>();
    std::mt19937_64 a(1), b(2);
    return {pcb::sample_surface_uniform(mesh, n, a, false).points,
            pcb::sample_surface_uniform(mesh, n, b, false).points};
}

void BM_Emd_Auction(benchmark::State& state) {
    const auto [p, g] = sets(static_cast<size_t>(state.range(0)));
    pcb::EmdResult r;
    for (auto _ : state) r = pcb::emd_auction(p, g, 1e-6);
    state.counters["emd"] = r.emd;
    state.counters["gap_rel"] = r.gap / r.emd;
    state.counters["phases"] = r.phases;
    state.counters["bids_per_point"] = static_cast<double>(r.bids) / static_cast<double>(p.size());
}

void BM_Emd_ExactHungarian(benchmark::State& state) {
    const auto [p, g] = sets(static_cast<size_t>(state.range(0)));
    double emd = 0;
    for (auto _ : state) emd = pcb::test::exact_emd(p, g);
    state.counters["emd"] = emd;
}

BENCHMARK(BM_Emd_Auction)->Arg(2048)->Arg(4096)->Arg(8192)->Unit(benchmark::kSecond)->Iterations(1);
BENCHMARK(BM_Emd_ExactHungarian)->Arg(2048)->Arg(4096)->Unit(benchmark::kSecond)->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
