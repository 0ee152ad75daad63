// ISS keypoints on one LiDAR scan: ours (`iss`, the PCL 1.13 port split over ctx.threads) beside
// PCL's ISSKeypoint3D (its OpenMP loop, setNumberOfThreads) and Open3D's ComputeISSKeypoints
// (OpenMP), at 1 and 2 threads, same points and parameters. The input: lidar_street scan_000
// through a 0.1 m voxel grid; salient radius 0.6 m, non-max radius 0.4 m, gammas 0.975, at least
// 5 neighbours. Counters: points in, keypoints out.
#include <benchmark/benchmark.h>
#include <omp.h>
#include <open3d/geometry/Keypoint.h>
#include <open3d/geometry/PointCloud.h>
#include <pcl/keypoints/iss_3d.h>
#include <pcl/search/kdtree.h>

#include "core/convert_pcl.hpp"
#include "core/hash.hpp"
#include "core/registry.hpp"

namespace pcb {
namespace {

constexpr double kSalient = 0.6, kNonMax = 0.4, kGamma = 0.975;
constexpr int kMinNeighbors = 5;

Params params_of(const std::vector<ParamSpec>& specs, const json& given) {
    return resolve_params(specs, given, "bench_iss");
}

const Cloud& scan() {
    static const Cloud c = [] {
        const DatasetInfo& street = *Registry::get().dataset("lidar_street");
        const DatasetItem item =
            street.make(params_of(street.params, {{"scans", 1}}), "scan_000", 1);
        const MethodInfo& vg = *Registry::get().method("voxel_grid");
        Context ctx{derive_seed(1, "scan_000"), 1};
        return vg.make_cloud_stage(params_of(vg.params, {{"leaf_m", 0.1}}))->apply(item.input, ctx);
    }();
    return c;
}

void BM_Iss_Ours(benchmark::State& state) {
    const Cloud& c = scan();
    const MethodInfo& iss = *Registry::get().method("iss");
    const auto detector =
        iss.make_detector(params_of(iss.params, {{"salient_radius_m", kSalient},
                                                 {"non_max_radius_m", kNonMax},
                                                 {"gamma_21", kGamma},
                                                 {"gamma_32", kGamma},
                                                 {"min_neighbors", kMinNeighbors}}));
    Context ctx{1, static_cast<int>(state.range(0))};
    size_t found = 0;
    for (auto _ : state) found = detector->detect(c, ctx).size();
    state.counters["points"] = static_cast<double>(c.size());
    state.counters["keypoints"] = static_cast<double>(found);
}

void BM_Iss_Pcl(benchmark::State& state) {
    const auto cloud = to_pcl_xyz(scan());
    size_t found = 0;
    for (auto _ : state) {
        pcl::ISSKeypoint3D<pcl::PointXYZ, pcl::PointXYZ> iss;
        iss.setInputCloud(cloud);
        iss.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
        iss.setSalientRadius(kSalient);
        iss.setNonMaxRadius(kNonMax);
        iss.setThreshold21(kGamma);
        iss.setThreshold32(kGamma);
        iss.setMinNeighbors(kMinNeighbors);
        iss.setNumberOfThreads(static_cast<unsigned>(state.range(0)));
        pcl::PointCloud<pcl::PointXYZ> out;
        iss.compute(out);
        found = out.size();
    }
    state.counters["points"] = static_cast<double>(cloud->size());
    state.counters["keypoints"] = static_cast<double>(found);
}

void BM_Iss_Open3d(benchmark::State& state) {
    open3d::geometry::PointCloud cloud;
    for (const auto& p : scan().points) cloud.points_.push_back(p.cast<double>());
    omp_set_num_threads(static_cast<int>(state.range(0)));
    size_t found = 0;
    for (auto _ : state)
        found = open3d::geometry::keypoint::ComputeISSKeypoints(cloud, kSalient, kNonMax, kGamma,
                                                                kGamma, kMinNeighbors)
                    ->points_.size();
    state.counters["points"] = static_cast<double>(cloud.points_.size());
    state.counters["keypoints"] = static_cast<double>(found);
}

BENCHMARK(BM_Iss_Ours)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Iss_Pcl)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Iss_Open3d)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace pcb

BENCHMARK_MAIN();
