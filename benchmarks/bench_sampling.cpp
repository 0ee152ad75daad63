// Poisson-disk surface sampling, 8192 points (the upsample_shapes ground truth) on CGAL's blade
// and bunny00 meshes normalised to the unit sphere: ours (datasets/poisson_disk: Yuksel's weighted
// sample elimination with precomputed neighbour weights and an indexed heap) beside Open3D's
// TriangleMesh::SamplePointsPoissonDisk (the same method, init_factor 5, recomputing each
// neighbour's weight by a radius search after every elimination). Both include the initial
// uniform sample. Also farthest point sampling (core/fps) of 8192 of 200k points, 1 and 2
// threads, and the uniform sampler alone. FPS on a noisy unit sphere: ours (kd-tree) beside the
// previous linear algorithm (one pass over all points per pick, copied below, one thread) for
// 25k of 100k and 4096 of 1M points, and ours alone for 2.8M of 3.5M (an upsampler's cut).
#include <benchmark/benchmark.h>
#include <open3d/geometry/PointCloud.h>
#include <open3d/geometry/TriangleMesh.h>
#include <open3d/utility/Random.h>

#include <limits>
#include <map>
#include <random>
#include <string>

#include "core/fps.hpp"
#include "datasets/catalogue.hpp"
#include "datasets/poisson_disk.hpp"
#include "datasets/sampling.hpp"

namespace {

const char* const kMeshes[] = {"blade", "bunny00"};

const pcb::Mesh& unit_mesh(size_t which) {
    static std::map<size_t, pcb::Mesh> cache;
    auto it = cache.find(which);
    if (it == cache.end())
        it = cache.emplace(which, pcb::normalize_unit_sphere(*pcb::catalogue_mesh(kMeshes[which])))
                 .first;
    return it->second;
}

void BM_PoissonDisk_Ours(benchmark::State& state) {
    const pcb::Mesh& mesh = unit_mesh(static_cast<size_t>(state.range(0)));
    const auto n = static_cast<size_t>(state.range(1));
    pcb::PoissonDiskOptions o;
    o.threads = static_cast<int>(state.range(2));
    uint64_t seed = 1;
    for (auto _ : state) {
        std::mt19937_64 rng(seed++);
        benchmark::DoNotOptimize(pcb::sample_surface_poisson_disk(mesh, n, rng, o));
    }
    state.SetLabel(kMeshes[state.range(0)]);
}

void BM_PoissonDisk_Open3d(benchmark::State& state) {
    const pcb::Mesh& mesh = unit_mesh(static_cast<size_t>(state.range(0)));
    const auto n = static_cast<size_t>(state.range(1));
    open3d::geometry::TriangleMesh m;
    for (const auto& v : mesh.vertices) m.vertices_.push_back(v.cast<double>());
    for (const auto& t : mesh.triangles) m.triangles_.emplace_back(t[0], t[1], t[2]);
    open3d::utility::random::Seed(1);
    for (auto _ : state) benchmark::DoNotOptimize(m.SamplePointsPoissonDisk(n, 5.0, nullptr, true));
    state.SetLabel(kMeshes[state.range(0)]);
}

void BM_UniformSample_Ours(benchmark::State& state) {
    const pcb::Mesh& mesh = unit_mesh(static_cast<size_t>(state.range(0)));
    const auto n = static_cast<size_t>(state.range(1));
    std::mt19937_64 rng(1);
    for (auto _ : state) benchmark::DoNotOptimize(pcb::sample_surface_uniform(mesh, n, rng, true));
    state.SetLabel(kMeshes[state.range(0)]);
}

void BM_Fps_Ours(benchmark::State& state) {
    static const pcb::Cloud points = [] {
        std::mt19937_64 rng(2);
        return pcb::sample_surface_uniform(unit_mesh(1), 200000, rng, false);
    }();
    const auto n = static_cast<size_t>(state.range(0));
    const int threads = static_cast<int>(state.range(1));
    for (auto _ : state)
        benchmark::DoNotOptimize(pcb::farthest_point_sample(points.points, n, 0, threads));
}

// Points on the unit sphere with 1% radial noise, cached per size.
const std::vector<pcb::Vec3f>& noisy_sphere(size_t n) {
    static std::map<size_t, std::vector<pcb::Vec3f>> cache;
    auto it = cache.find(n);
    if (it != cache.end()) return it->second;
    std::mt19937_64 rng(n);
    std::normal_distribution<double> g(0.0, 1.0);
    std::vector<pcb::Vec3f> p(n);
    for (auto& q : p) {
        const pcb::Vec3d d = pcb::Vec3d(g(rng), g(rng), g(rng)).normalized();
        q = (d * (1.0 + 0.01 * g(rng))).cast<float>();
    }
    return cache.emplace(n, std::move(p)).first->second;
}

// The previous core/fps algorithm (serial path): O(N·n), the reference for the speed-up.
std::vector<size_t> fps_linear(const std::vector<pcb::Vec3f>& p, size_t n, size_t start) {
    const size_t N = p.size();
    std::vector<double> x(N), y(N), z(N), dist(N, std::numeric_limits<double>::infinity());
    for (size_t i = 0; i < N; ++i) x[i] = p[i].x(), y[i] = p[i].y(), z[i] = p[i].z();
    std::vector<size_t> out{start};
    dist[start] = -1.0;
    while (out.size() < n) {
        const size_t q = out.back();
        double best = -1.0;
        size_t arg = 0;
        for (size_t i = 0; i < N; ++i) {
            double di = dist[i];
            if (di < 0.0) continue;
            const double dx = x[i] - x[q], dy = y[i] - y[q], dz = z[i] - z[q];
            const double dd = dx * dx + dy * dy + dz * dz;
            if (dd < di) dist[i] = di = dd;
            if (di > best) best = di, arg = i;
        }
        dist[arg] = -1.0;
        out.push_back(arg);
    }
    return out;
}

// Args: points N, picks n.
void BM_FpsSphere_Ours(benchmark::State& state) {
    const auto& p = noisy_sphere(static_cast<size_t>(state.range(0)));
    for (auto _ : state)
        benchmark::DoNotOptimize(
            pcb::farthest_point_sample(p, static_cast<size_t>(state.range(1)), 0, 1));
}

void BM_FpsSphere_Linear(benchmark::State& state) {
    const auto& p = noisy_sphere(static_cast<size_t>(state.range(0)));
    for (auto _ : state)
        benchmark::DoNotOptimize(fps_linear(p, static_cast<size_t>(state.range(1)), 0));
}

// Args: mesh (0 blade, 1 bunny00), points, threads.
BENCHMARK(BM_PoissonDisk_Ours)
    ->Args({0, 8192, 1})
    ->Args({1, 8192, 1})
    ->Args({0, 8192, 2})
    ->Args({1, 8192, 2})
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PoissonDisk_Open3d)->Args({0, 8192})->Args({1, 8192})->Unit(benchmark::kMillisecond);
BENCHMARK(BM_UniformSample_Ours)->Args({0, 40960})->Args({1, 40960})->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Fps_Ours)->Args({8192, 1})->Args({8192, 2})->Unit(benchmark::kMillisecond);
BENCHMARK(BM_FpsSphere_Ours)
    ->Args({100000, 25000})
    ->Args({1000000, 4096})
    ->Args({3500000, 2800000})
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_FpsSphere_Linear)
    ->Args({100000, 25000})
    ->Args({1000000, 4096})
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
