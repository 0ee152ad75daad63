// SOR on a 1M-point noisy shell: `sor` (ours) beside its peers `sor_pcl` and
// `sor_open3d` at k = 50, std_mul = 1, one thread each (plus `sor`, `sor_open3d` on 2), and `fcsor`
// (the paper's 10 clusters, k = 50, mu = 1) with its agreement with `sor` as counters.
// Shell: 980,000 points on the unit sphere with Gaussian noise (sigma = 0.01 per coordinate)
// and 20,000 outliers uniform in [-1.1, 1.1]^3 (indices >= 980,000), seed 42.
// Counters: kept points, outliers_removed (of the 20,000), differs_from_sor (points decided
// otherwise than by `sor` on 1 thread); fcsor also: agree (share of points with
// sor's decision), jaccard_kept, jaccard_removed (|A and B| / |A or B| of the removed sets),
// points_checked. Run: build-sor/benchmarks/bench_sor [--benchmark_filter=...]
#include <benchmark/benchmark.h>

#include <cstdlib>

#include "core/random.hpp"
#include "core/registry.hpp"

namespace pcb {
namespace {

constexpr size_t kShell = 980000, kOutliers = 20000;

const Cloud& shell() {
    static const Cloud cloud = [] {
        std::mt19937_64 rng(42);
        Cloud c;
        c.points.reserve(kShell + kOutliers);
        for (size_t i = 0; i < kShell; ++i) {
            Vec3d dir(normal01(rng), normal01(rng), normal01(rng));
            dir.normalize();
            const Vec3d noise(normal01(rng), normal01(rng), normal01(rng));
            c.points.push_back((dir + 0.01 * noise).cast<float>());
        }
        for (size_t i = 0; i < kOutliers; ++i) {
            const Vec3d p(uniform01(rng), uniform01(rng), uniform01(rng));
            c.points.push_back(((p.array() - 0.5) * 2.2).matrix().cast<float>());
        }
        for (size_t i = 0; i < c.size(); ++i) c.intensity.push_back(static_cast<float>(i));
        return c;
    }();
    return cloud;
}

Cloud run(const std::string& method, const json& params, int threads, Context* out = nullptr) {
    const MethodInfo* info = Registry::get().method(method);
    Context ctx{42, threads};
    Cloud result =
        info->make_cloud_stage(resolve_params(info->params, params, method))->apply(shell(), ctx);
    if (out) *out = ctx;
    return result;
}

// Removed flags (1 = removed) of a filter's output, by the intensity index.
std::vector<uint8_t> removed(const Cloud& out) {
    std::vector<uint8_t> flag(shell().size(), 1);
    for (float v : out.intensity) flag[static_cast<size_t>(v)] = 0;
    return flag;
}

const std::vector<uint8_t>& sor_removed() {
    static const auto flag = removed(run("sor", {{"k", 50}, {"std_mul", 1.0}}, 1));
    return flag;
}

void report(benchmark::State& state, const Cloud& out) {
    const auto flag = removed(out);
    size_t outliers = 0, differ = 0;
    for (size_t i = kShell; i < flag.size(); ++i) outliers += flag[i];
    for (size_t i = 0; i < flag.size(); ++i) differ += flag[i] != sor_removed()[i];
    state.counters["kept"] = static_cast<double>(out.size());
    state.counters["outliers_removed"] = static_cast<double>(outliers);
    state.counters["differs_from_sor"] = static_cast<double>(differ);
}

void BM_Sor(benchmark::State& state, const char* method) {
    const int threads = static_cast<int>(state.range(0));
    sor_removed();
    Cloud out;
    for (auto _ : state) out = run(method, {{"k", 50}, {"std_mul", 1.0}}, threads);
    report(state, out);
}

void BM_Fcsor(benchmark::State& state, const char* band) {
    sor_removed();
    Cloud out;
    Context ctx;
    for (auto _ : state) out = run("fcsor", {{"band", band}}, 1, &ctx);
    report(state, out);
    const auto a = removed(out), &b = sor_removed();
    size_t agree = 0, both = 0, either = 0;
    for (size_t i = 0; i < a.size(); ++i)
        agree += a[i] == b[i], both += a[i] && b[i], either += a[i] || b[i];
    const auto n = static_cast<double>(a.size());
    state.counters["agree"] = static_cast<double>(agree) / n;
    state.counters["jaccard_kept"] = (n - static_cast<double>(either)) / (n - both);
    state.counters["jaccard_removed"] = static_cast<double>(both) / static_cast<double>(either);
    state.counters["points_checked"] = ctx.counts["points_checked"];
}

#define PCB_SOR_BENCH(...) \
    BENCHMARK_CAPTURE(__VA_ARGS__)->Unit(benchmark::kMillisecond)->UseRealTime()
PCB_SOR_BENCH(BM_Sor, sor, "sor")->Arg(1)->Arg(2);
PCB_SOR_BENCH(BM_Sor, sor_pcl, "sor_pcl")->Arg(1);
PCB_SOR_BENCH(BM_Sor, sor_open3d, "sor_open3d")->Arg(1)->Arg(2);
PCB_SOR_BENCH(BM_Fcsor, fcsor_two_sided, "two_sided");
PCB_SOR_BENCH(BM_Fcsor, fcsor_upper, "upper");

}  // namespace
}  // namespace pcb

int main(int argc, char** argv) {
    // Open3D 0.16 follows the thread count sor_open3d sets (ctx.threads) only when
    // OMP_NUM_THREADS is in the environment (see sor_open3d.cpp); keep a caller's value.
    setenv("OMP_NUM_THREADS", "1", 0);
    benchmark::Initialize(&argc, argv);
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    return 0;
}
