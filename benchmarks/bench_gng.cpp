// GNG (kernels/gng/gng.hpp) on one room_scan view (640x480 Kinect-like, ~300k points): the
// paper's configurations with the fast network on one thread (targets: 20000 neurons, lambda
// 1000, i.e. 2e7 signals, under 5 s and at least 4M signals/s), and fast vs the naive twin
// (tests/gng_naive.hpp: linear scans, eager decay) at 5000 neurons, lambda 250. Also the grid
// query alone, and the conformance suite's case: default parameters on 400 points (library
// call, so without the adapter's clamp to one neuron per point).
#include <benchmark/benchmark.h>

#include <random>

#include "core/random.hpp"
#include "core/registry.hpp"
#include "kernels/gng/gng.hpp"
#include "tests/gng_naive.hpp"

namespace {

const pcb::Cloud& room_view() {
    static const pcb::Cloud cloud = [] {
        const pcb::DatasetInfo& room = *pcb::Registry::get().dataset("room_scan");
        const pcb::Params p = pcb::resolve_params(room.params, pcb::json::object(), "bench");
        return room.make(p, room.items(p).front(), 1).input;
    }();
    return cloud;
}

pcb::GngConfig config(const benchmark::State& state) {
    pcb::GngConfig cfg;
    cfg.neurons = state.range(0);
    cfg.lambda = state.range(1);
    return cfg;
}

void report(benchmark::State& state, const pcb::GngNetwork& net, size_t points) {
    state.counters["points"] = static_cast<double>(points);
    state.counters["neurons"] = static_cast<double>(net.positions.size());
    state.counters["edges"] = static_cast<double>(net.edges.size());
    state.counters["signals"] = static_cast<double>(net.signals_used);
    state.counters["signals_per_s"] =
        benchmark::Counter(static_cast<double>(net.signals_used), benchmark::Counter::kIsRate);
}

void BM_Gng_Fast(benchmark::State& state) {
    const pcb::Cloud& cloud = room_view();
    pcb::GngNetwork net;
    for (auto _ : state) net = pcb::grow_gng(cloud.points, config(state), 1);
    report(state, net, cloud.size());
}

void BM_Gng_NaiveEager(benchmark::State& state) {
    const pcb::Cloud& cloud = room_view();
    pcb::GngNetwork net;
    for (auto _ : state) {
        pcb::test::NaiveGng naive(cloud.points, config(state), 1, /*lazy=*/false);
        while (!naive.done()) naive.step();
        net = naive.network();
    }
    report(state, net, cloud.size());
}

// The conformance suite's tiny cloud (two 0.2 m planes, 400 points), default parameters.
void BM_Gng_Defaults400(benchmark::State& state) {
    std::mt19937_64 rng(11);
    std::vector<pcb::Vec3f> pts;
    for (int i = 0; i < 400; ++i) {
        const auto a = static_cast<float>(pcb::uniform01(rng) * 0.2);
        const auto b = static_cast<float>(pcb::uniform01(rng) * 0.2);
        pts.push_back(i % 2 ? pcb::Vec3f(a, 0.f, b) : pcb::Vec3f(a, b, 0.f));
    }
    pcb::GngNetwork net;
    for (auto _ : state) net = pcb::grow_gng(pts, pcb::GngConfig{}, 123);
    report(state, net, pts.size());
}

// The grid's two-nearest query alone, for 2^20 prefetched input points, on a network trained
// with a short lambda (quicker to build; the query does not care).
void BM_Gng_NearestTwo(benchmark::State& state) {
    const pcb::Cloud& cloud = room_view();
    pcb::GngConfig cfg = config(state);
    pcb::GngTrainer trainer(cloud.points, cfg, 1);
    while (!trainer.done()) trainer.step();
    std::mt19937_64 rng(5);
    std::vector<uint32_t> idx(1 << 20);
    for (auto& i : idx) i = static_cast<uint32_t>(pcb::uniform_index(rng, cloud.size()));
    uint64_t sum = 0;
    for (auto _ : state)
        for (size_t k = 0; k < idx.size(); ++k) {
            if (k + 16 < idx.size()) __builtin_prefetch(&cloud.points[idx[k + 16]]);
            sum += trainer.nearest_two(cloud.points[idx[k]]).first;
        }
    benchmark::DoNotOptimize(sum);
    state.counters["cells"] = static_cast<double>(trainer.grid_cells());
    state.counters["queries_per_s"] = benchmark::Counter(
        static_cast<double>(idx.size()), benchmark::Counter::kIsIterationInvariantRate);
}

BENCHMARK(BM_Gng_Fast)
    ->Args({20000, 1000})
    ->Args({10000, 500})
    ->Args({5000, 250})
    ->Iterations(1)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Gng_NaiveEager)
    ->Args({5000, 250})
    ->Iterations(1)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Gng_NearestTwo)->Args({20000, 50})->Args({5000, 50})->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Gng_Defaults400)->UseRealTime()->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
