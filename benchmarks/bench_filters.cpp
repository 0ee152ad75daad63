// Voxel-grid downsampling of a 1M-point noisy unit shell (sigma 0.01 m, 2% outliers uniform in
// [-1.5, 1.5]^3) at a 0.02 m leaf: our voxel_grid (1 and 2 threads) beside PCL's VoxelGrid and
// Open3D's VoxelDownSample on the same points, each peer timed on its own cloud type (conversion
// outside the timing) and through its adapter (conversion inside, as a run sees it). The same
// with normals and colours, where every implementation averages those fields too. Counter
// out_points: the output size (ours equals PCL's; Open3D's cells are offset, so it differs).
#include <benchmark/benchmark.h>
#include <pcl/filters/voxel_grid.h>

#include "core/convert_open3d.hpp"
#include "core/convert_pcl.hpp"
#include "core/random.hpp"
#include "core/registry.hpp"

namespace pcb {
namespace {

constexpr double kLeaf = 0.02;

Cloud make_shell(size_t n, bool fields) {
    std::mt19937_64 rng(2024);
    Cloud c;
    for (size_t i = 0; i < n; ++i) {
        Vec3d d(normal01(rng), normal01(rng), normal01(rng));
        d.normalize();
        const bool outlier = uniform01(rng) < 0.02;
        const Vec3d p = outlier ? Vec3d(3 * uniform01(rng) - 1.5, 3 * uniform01(rng) - 1.5,
                                        3 * uniform01(rng) - 1.5)
                                : d * (1.0 + 0.01 * normal01(rng));
        c.points.push_back(p.cast<float>());
        if (!fields) continue;
        c.normals.push_back(d.cast<float>());
        c.colors.push_back(Rgb8{static_cast<uint8_t>(uniform_index(rng, 256)), 128, 7});
    }
    return c;
}

const Cloud& shell(bool fields) {
    static const Cloud plain = make_shell(1000000, false), full = make_shell(1000000, true);
    return fields ? full : plain;
}

void run_stage(benchmark::State& state, const char* name, bool fields, int threads) {
    const MethodInfo* info = Registry::get().method(name);
    const auto stage =
        info->make_cloud_stage(resolve_params(info->params, {{"leaf_m", kLeaf}}, name));
    const Cloud& in = shell(fields);
    size_t out = 0;
    for (auto _ : state) {
        Context ctx{1, threads};
        out = stage->apply(in, ctx).size();
    }
    state.counters["out_points"] = static_cast<double>(out);
}

void BM_voxel_grid(benchmark::State& s) { run_stage(s, "voxel_grid", s.range(0), int(s.range(1))); }
void BM_voxel_grid_pcl_adapter(benchmark::State& s) {
    run_stage(s, "voxel_grid_pcl", s.range(0), 1);
}
void BM_voxel_grid_open3d_adapter(benchmark::State& s) {
    run_stage(s, "voxel_grid_open3d", s.range(0), 1);
}

template <class P>
void pcl_voxel(benchmark::State& state, const typename pcl::PointCloud<P>::Ptr& in) {
    pcl::VoxelGrid<P> grid;
    grid.setInputCloud(in);
    const auto leaf = static_cast<float>(kLeaf);
    grid.setLeafSize(leaf, leaf, leaf);
    pcl::PointCloud<P> out;
    for (auto _ : state) grid.filter(out);
    state.counters["out_points"] = static_cast<double>(out.size());
}

void BM_pcl_VoxelGrid(benchmark::State& s) {
    if (s.range(0))
        pcl_voxel<pcl::PointXYZRGBNormal>(s, to_pcl_rgb_normal(shell(true)));
    else
        pcl_voxel<pcl::PointXYZ>(s, to_pcl_xyz(shell(false)));
}

void BM_open3d_VoxelDownSample(benchmark::State& state) {
    const open3d::geometry::PointCloud in = to_open3d(shell(state.range(0)));
    size_t out = 0;
    for (auto _ : state) out = in.VoxelDownSample(kLeaf)->points_.size();
    state.counters["out_points"] = static_cast<double>(out);
}

// range(0): 0 = positions only, 1 = normals and colours too; range(1): our threads.
BENCHMARK(BM_voxel_grid)
    ->ArgsProduct({{0, 1}, {1, 2}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_pcl_VoxelGrid)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_open3d_VoxelDownSample)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_voxel_grid_pcl_adapter)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_voxel_grid_open3d_adapter)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace pcb

BENCHMARK_MAIN();
