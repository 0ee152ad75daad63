// Nearest-neighbour distances, the kernel of chamfer_l1_avg / hausdorff: for every query point
// the distance to its nearest target point, index build included. Ours (nanoflann k-d tree,
// core/knn.hpp) beside PCL's KdTreeFLANN and Open3D's KDTreeFlann, single thread, same points
// (area-uniform samples of CGAL's bunny00).
#include <benchmark/benchmark.h>
#include <open3d/geometry/KDTreeFlann.h>
#include <open3d/geometry/PointCloud.h>
#include <pcl/kdtree/kdtree_flann.h>

#include "benchmarks/bench_util.hpp"
#include "core/convert_pcl.hpp"
#include "core/knn.hpp"

namespace {

using pcb::bench::sample;

void BM_NnDistances_Ours(benchmark::State& state) {
    const auto n = static_cast<size_t>(state.range(0));
    const auto& target = sample(n, 1);
    const auto& queries = sample(n, 2);
    for (auto _ : state) {
        const pcb::KdTree tree(target.points);
        benchmark::DoNotOptimize(pcb::nn_distances(queries.points, tree, 1));
    }
    state.SetItemsProcessed(static_cast<int64_t>(state.iterations() * n));
}

void BM_NnDistances_PclKdTreeFlann(benchmark::State& state) {
    const auto n = static_cast<size_t>(state.range(0));
    const auto target = pcb::to_pcl_xyz(sample(n, 1));
    const auto queries = pcb::to_pcl_xyz(sample(n, 2));
    std::vector<int> index(1);
    std::vector<float> sq_dist(1);
    for (auto _ : state) {
        pcl::KdTreeFLANN<pcl::PointXYZ> tree;
        tree.setInputCloud(target);
        std::vector<double> out(queries->size());
        for (size_t i = 0; i < queries->size(); ++i) {
            tree.nearestKSearch((*queries)[i], 1, index, sq_dist);
            out[i] = std::sqrt(static_cast<double>(sq_dist[0]));
        }
        benchmark::DoNotOptimize(out);
    }
    state.SetItemsProcessed(static_cast<int64_t>(state.iterations() * n));
}

std::shared_ptr<open3d::geometry::PointCloud> to_open3d(const pcb::Cloud& c) {
    auto pc = std::make_shared<open3d::geometry::PointCloud>();
    pc->points_.reserve(c.size());
    for (const auto& p : c.points) pc->points_.push_back(p.cast<double>());
    return pc;
}

void BM_NnDistances_Open3dKdTreeFlann(benchmark::State& state) {
    const auto n = static_cast<size_t>(state.range(0));
    const auto target = to_open3d(sample(n, 1));
    const auto queries = to_open3d(sample(n, 2));
    std::vector<int> index(1);
    std::vector<double> sq_dist(1);
    for (auto _ : state) {
        open3d::geometry::KDTreeFlann tree(*target);
        std::vector<double> out(queries->points_.size());
        for (size_t i = 0; i < out.size(); ++i) {
            tree.SearchKNN(queries->points_[i], 1, index, sq_dist);
            out[i] = std::sqrt(sq_dist[0]);
        }
        benchmark::DoNotOptimize(out);
    }
    state.SetItemsProcessed(static_cast<int64_t>(state.iterations() * n));
}

// The two halves of ours: building the index, and querying a built one.
void BM_KdTreeBuild_Ours(benchmark::State& state) {
    const auto& target = sample(static_cast<size_t>(state.range(0)), 1);
    for (auto _ : state) benchmark::DoNotOptimize(pcb::KdTree(target.points).size());
}
void BM_KdTreeQueries_Ours(benchmark::State& state) {
    const auto n = static_cast<size_t>(state.range(0));
    const pcb::KdTree tree(sample(n, 1).points);
    const auto& queries = sample(n, 2);
    for (auto _ : state) benchmark::DoNotOptimize(pcb::nn_distances(queries.points, tree, 1));
}
BENCHMARK(BM_KdTreeBuild_Ours)->Arg(1000000)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_KdTreeQueries_Ours)->Arg(1000000)->Unit(benchmark::kMillisecond);

BENCHMARK(BM_NnDistances_Ours)->Arg(20000)->Arg(200000)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_NnDistances_PclKdTreeFlann)->Arg(20000)->Arg(200000)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_NnDistances_Open3dKdTreeFlann)->Arg(20000)->Arg(200000)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
