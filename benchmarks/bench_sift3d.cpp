// SIFT3D as papers/000's gng_keypoints runs it (3 octaves, 4 scales per octave, contrast 0, depth
// as the intensity) on one raw 640x480 room_scan view (~300k points), min scale 0.05 and 0.1 m:
// our `sift3d` adapter (PCL's SIFTKeypoint one octave at a time, then the |DoG| response PCL
// does not output, recomputed at each keypoint, and each keypoint snapped to its nearest input
// point) beside PCL's SIFTKeypoint called once for all octaves on the same points. PCL's is
// single-threaded, so is the adapter. Counters: points in, keypoints out, process CPU time.
#include <benchmark/benchmark.h>
#include <pcl/keypoints/sift_keypoint.h>

#include "benchmarks/bench_util.hpp"
#include "core/registry.hpp"

namespace {

constexpr int kOctaves = 3, kScales = 4;

double min_scale(const benchmark::State& state) { return double(state.range(0)) / 100.0; }

void BM_Sift3d_Ours(benchmark::State& state) {
    const pcb::Cloud& view = pcb::bench::raw_room_view();
    const pcb::MethodInfo& sift = *pcb::Registry::get().method("sift3d");
    const auto detector = sift.make_detector(pcb::resolve_params(sift.params,
                                                                 {{"min_scale_m", min_scale(state)},
                                                                  {"octaves", kOctaves},
                                                                  {"scales_per_octave", kScales},
                                                                  {"min_contrast_m", 0.0}},
                                                                 "bench_sift3d"));
    pcb::Context ctx{1, 1};
    size_t found = 0;
    double cpu = 0;
    for (auto _ : state) {
        const double t0 = pcb::bench::cpu_seconds();
        found = detector->detect(view, ctx).size();
        cpu += pcb::bench::cpu_seconds() - t0;
    }
    state.counters["points"] = double(view.size());
    state.counters["keypoints"] = double(found);
    state.counters["cpu_s"] = cpu / double(state.iterations());
}

void BM_Sift3d_Pcl(benchmark::State& state) {
    const pcb::Cloud& view = pcb::bench::raw_room_view();
    auto cloud = std::make_shared<pcl::PointCloud<pcl::PointXYZI>>();
    for (const auto& p : view.points) {
        pcl::PointXYZI q;
        q.x = p.x(), q.y = p.y(), q.z = p.z(), q.intensity = p.norm();  // depth, as the adapter
        cloud->push_back(q);
    }
    size_t found = 0;
    double cpu = 0;
    for (auto _ : state) {
        const double t0 = pcb::bench::cpu_seconds();
        pcl::SIFTKeypoint<pcl::PointXYZI, pcl::PointWithScale> sift;
        sift.setInputCloud(cloud);
        sift.setScales(static_cast<float>(min_scale(state)), kOctaves, kScales);
        sift.setMinimumContrast(0.0f);
        pcl::PointCloud<pcl::PointWithScale> out;
        sift.compute(out);
        found = out.size();
        cpu += pcb::bench::cpu_seconds() - t0;
    }
    state.counters["keypoints"] = double(found);
    state.counters["cpu_s"] = cpu / double(state.iterations());
}

}  // namespace

BENCHMARK(BM_Sift3d_Ours)->Arg(5)->Arg(10)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Sift3d_Pcl)->Arg(5)->Arg(10)->Unit(benchmark::kMillisecond)->UseRealTime();

BENCHMARK_MAIN();
