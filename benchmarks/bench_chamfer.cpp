// Chamfer (chamfer_l1_avg) + F-score@0.01 from both directional NN distances: ours (the grid of
// kernels/common/nn_grid.hpp, metrics/cache.hpp two_way_distances) beside Open3D's
// ComputePointCloudDistance run both ways, at equal thread counts (Open3D through OpenMP). Points:
// two independent uniform samples of CGAL's bunny00, N vs N.
#include <benchmark/benchmark.h>
#include <omp.h>
#include <open3d/geometry/PointCloud.h>

#include "benchmarks/bench_util.hpp"
#include "metrics/cache.hpp"

namespace {

using pcb::bench::sample;

template <class V>
std::pair<double, double> chamfer_fscore(const V& p_to_g, const V& g_to_p, double tau) {
    double sp = 0, sg = 0, hp = 0, hg = 0;
    for (double d : p_to_g) sp += d, hp += d <= tau;
    for (double d : g_to_p) sg += d, hg += d <= tau;
    const double np = static_cast<double>(p_to_g.size()), ng = static_cast<double>(g_to_p.size());
    const double pr = hp / np, re = hg / ng;
    return {0.5 * (sp / np + sg / ng), pr + re > 0 ? 2 * pr * re / (pr + re) : 0.0};
}

void BM_ChamferFscore_Ours(benchmark::State& state) {
    const auto n = static_cast<size_t>(state.range(0));
    const pcb::Cloud &p = sample(n, 1), &g = sample(n, 2);
    pcb::MetricInput in;
    in.pred = &p, in.gt = &g, in.threads = static_cast<int>(state.range(1));
    std::pair<double, double> r;
    for (auto _ : state) {
        const auto d = pcb::two_way_distances(in, "bench");
        r = chamfer_fscore(d->p_to_g, d->g_to_p, 0.01);
    }
    state.counters["chamfer"] = r.first;
    state.counters["fscore"] = r.second;
}

void BM_ChamferFscore_Open3d(benchmark::State& state) {
    const auto n = static_cast<size_t>(state.range(0));
    open3d::geometry::PointCloud p, g;
    for (const auto& x : sample(n, 1).points) p.points_.push_back(x.cast<double>());
    for (const auto& x : sample(n, 2).points) g.points_.push_back(x.cast<double>());
    omp_set_num_threads(static_cast<int>(state.range(1)));
    std::pair<double, double> r;
    for (auto _ : state) {
        const auto pg = p.ComputePointCloudDistance(g);
        const auto gp = g.ComputePointCloudDistance(p);
        r = chamfer_fscore(pg, gp, 0.01);
    }
    state.counters["chamfer"] = r.first;
    state.counters["fscore"] = r.second;
}

BENCHMARK(BM_ChamferFscore_Ours)->Args({1000000, 1})->Args({1000000, 2})->Unit(benchmark::kSecond);
BENCHMARK(BM_ChamferFscore_Open3d)
    ->Args({1000000, 1})
    ->Args({1000000, 2})
    ->Unit(benchmark::kSecond);

}  // namespace

BENCHMARK_MAIN();
