// Upsampling x4 through the registered adapters, as a run calls them (conversion and the FPS of
// the output-size protocol included): 2048 -> 8192 points of the catalogue blade (normalised to
// the unit sphere, uniform surface samples, the PU-GAN input size) for every upsampler with its
// automatic sizes, and a 700k-point noisy blade scan (papers/001's filtered blade size; Gaussian
// noise 0.001 of the unit-sphere radius) with mls_upsample_pcl sample_local_plane, the fastest
// of them, and GPU-GAN (the learned upsamplers: pu_net, mpu, pu_gan, gpu_gan with their committed
// models, at 1 and 2 threads: the models run on one thread, the threads share the rest; wall
// time). Counters: points_made (before FPS), out_points (= 4 N), patches. Needs libcgal-demo.
#include <benchmark/benchmark.h>

#include <map>

#include "core/registry.hpp"
#include "datasets/catalogue.hpp"
#include "datasets/sampling.hpp"

namespace pcb {
namespace {

const Cloud& blade(size_t n) {
    static std::map<size_t, Cloud> clouds;
    auto it = clouds.find(n);
    if (it != clouds.end()) return it->second;
    const Mesh mesh = normalize_unit_sphere(*catalogue_mesh("blade"));
    std::mt19937_64 rng(n);
    Cloud c = sample_surface_uniform(mesh, n, rng, false);
    if (n > 100000) add_gaussian_noise(c, 0.001, rng);
    return clouds.emplace(n, std::move(c)).first->second;
}

void upsample(benchmark::State& state, const char* name, const json& params, size_t n,
              int threads) {
    const MethodInfo* info = Registry::get().method(name);
    const auto stage = info->make_cloud_stage(resolve_params(info->params, params, name));
    const Cloud& in = blade(n);
    Context last;
    size_t out = 0;
    for (auto _ : state) {
        Context ctx{1, threads};
        out = stage->apply(in, ctx).size();
        last = ctx;
    }
    state.counters["points_made"] = last.counts["points_made"];
    if (last.counts.count("patches")) state.counters["patches"] = last.counts["patches"];
    state.counters["out_points"] = static_cast<double>(out);
}

void BM_mls_plane(benchmark::State& s) {
    upsample(s, "mls_upsample_pcl", {{"method", "sample_local_plane"}}, size_t(s.range(0)),
             int(s.range(1)));
}
void BM_mls_density(benchmark::State& s) {
    upsample(s, "mls_upsample_pcl", {{"method", "random_uniform_density"}}, size_t(s.range(0)),
             int(s.range(1)));
}
void BM_mls_dilation(benchmark::State& s) {
    upsample(s, "mls_upsample_pcl", {{"method", "voxel_grid_dilation"}}, size_t(s.range(0)),
             int(s.range(1)));
}
void BM_ear_cgal(benchmark::State& s) {
    upsample(s, "ear_cgal", json::object(), size_t(s.range(0)), int(s.range(1)));
}

void BM_learned(benchmark::State& s, const char* name) {
    upsample(s, name, json::object(), size_t(s.range(0)), int(s.range(1)));
}

BENCHMARK(BM_mls_plane)->Args({2048, 1})->Args({2048, 2})->Unit(benchmark::kMillisecond);
BENCHMARK(BM_mls_density)->Args({2048, 1})->Unit(benchmark::kMillisecond);
BENCHMARK(BM_mls_dilation)->Args({2048, 1})->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ear_cgal)->Args({2048, 1})->Unit(benchmark::kMillisecond);
// 2048 -> 8192 at 1 and 2 threads, one benchmark per committed learned upsampler.
const bool learned_registered = [] {
    for (const char* name : {"pu_net", "mpu", "pu_gan", "gpu_gan"})
        benchmark::RegisterBenchmark((std::string("BM_learned/") + name).c_str(),
                                     [name](benchmark::State& s) { BM_learned(s, name); })
            ->Args({2048, 1})
            ->Args({2048, 2})
            ->Unit(benchmark::kMillisecond)
            ->UseRealTime();
    return true;
}();
BENCHMARK_CAPTURE(BM_learned, gpu_gan_700k, "gpu_gan")
    ->Args({700000, 2})
    ->Iterations(1)
    ->Unit(benchmark::kSecond)
    ->UseRealTime();
BENCHMARK(BM_mls_plane)
    ->Args({700000, 1})
    ->Args({700000, 2})
    ->Iterations(1)
    ->Unit(benchmark::kSecond);

}  // namespace
}  // namespace pcb

BENCHMARK_MAIN();
