// sor_open3d: Open3D 0.16's PointCloud::RemoveStatisticalOutliers, the peer of `sor`.
//
// Parameter mapping (cpp/open3d/geometry/PointCloud.cpp, 0.16): Open3D's KNN search on the
// cloud itself returns the query point first (distance 0) and averages over all nb_neighbors
// results, so our k maps to nb_neighbors = k + 1: avg_i = (sum of the k other distances)/(k+1)
// = d_i * k/(k+1), a common factor that scales the mean and the std alike. Open3D then takes
// mean = sum(avg > 0)/n and std = sqrt(sum over avg > 0 of (avg - mean)^2 / (n - 1)) (Bessel, as
// PCL) and keeps i iff 0 < avg_i < mean + std_ratio * std; std_ratio = our std_mul. So the kept
// set equals sor(k, std_mul)'s except (1) points with k or more exact duplicates (avg = 0),
// which Open3D removes and leaves out of its std, (2) a point exactly on the threshold (< vs
// <=), (3) points within ~1e-7 relative of it: Open3D's distances are double, PCL's squared
// distances float. Open3D requires std_ratio > 0, hence std_mul > 0 here.
//
// Threads: Open3D runs its loop under OpenMP with num_threads(EstimateMaxThreads()), which in
// 0.16 returns omp_get_max_threads() only when OMP_NUM_THREADS or OMP_DYNAMIC is set in the
// environment and the number of physical cores otherwise. The adapter sets the calling
// thread's OpenMP thread count to ctx.threads (and restores it after), so ctx.threads is
// honoured when OMP_NUM_THREADS is set (bench_sor sets it); otherwise Open3D uses every core.
// Points with a non-finite coordinate are not given to Open3D (its tree would be undefined)
// and are dropped. Output: kept points in input order with every optional field.
#include <open3d/geometry/PointCloud.h>

#include <algorithm>
#include <tuple>

#include "core/omp_scope.hpp"
#include "core/registry.hpp"
#include "kernels/sor/sor_kernel.hpp"

namespace pcb {
namespace {

struct SorOpen3d final : CloudStage {
    int64_t k;
    double std_mul;
    explicit SorOpen3d(const Params& p) : k(p.integer("k")), std_mul(p.real("std_mul")) {}

    Cloud apply(const Cloud& input, Context& ctx) const override {
        sor::check_input("sor_open3d", input, k);
        const std::vector<size_t> source = finite_indices(input);  // Open3D point -> input index
        open3d::geometry::PointCloud pc;
        pc.points_.reserve(source.size());
        for (size_t i : source) pc.points_.push_back(input.points[i].cast<double>());
        std::vector<size_t> kept;
        {
            OmpThreadsScope threads(ctx.threads);
            kept = std::get<1>(pc.RemoveStatisticalOutliers(static_cast<size_t>(k) + 1, std_mul));
        }
        Cloud out = input.empty_like(kept.size());
        for (const size_t i : kept) out.push_from(input, source[i]);
        return out;
    }
};

PCB_REGISTER_FILTER("sor_open3d", SorOpen3d, 1,
                    "Open3D RemoveStatisticalOutliers with nb_neighbors = k + 1 (it counts the "
                    "point itself): drops points whose mean distance exceeds mean + std_mul * std",
                    param("k", 50, at_least(1),
                          "neighbours averaged per point, the point itself excluded "
                          "(Open3D nb_neighbors = k + 1)",
                          "points"),
                    param("std_mul", 1.0, positive(),
                          "threshold = mean + std_mul * sample std, in standard deviations "
                          "(Open3D std_ratio)"));

}  // namespace
}  // namespace pcb
