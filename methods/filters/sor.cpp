// sor: statistical outlier removal with the semantics of PCL 1.13's StatisticalOutlierRemoval
// (pcl/filters/impl/statistical_outlier_removal.hpp, applyFilterIndices), on our own exact kNN:
//   d_i = mean distance from point i to its k nearest other points (PCL searches k + 1 and drops
//         the first result, which is the point itself or a duplicate at distance 0);
//   threshold = mean(d) + std_mul * std(d), std the sample one (n - 1), sums in double;
//   point i kept iff d_i <= threshold (PCL removes d_i > threshold).
// Every floating-point step follows PCL's (see sor_kernel.hpp), so the kept set equals
// sor_pcl's on the same input; points with a non-finite coordinate are kept, as PCL keeps them.
// Output: the kept points in input order with every optional field. Threads change nothing.
#include "core/registry.hpp"
#include "kernels/sor/sor_kernel.hpp"

namespace pcb {
namespace {

struct Sor final : CloudStage {
    int64_t k;
    double std_mul;
    explicit Sor(const Params& p) : k(p.integer("k")), std_mul(p.real("std_mul")) {}

    Cloud apply(const Cloud& input, Context& ctx) const override {
        sor::check_input("sor", input, k);
        const std::vector<float> d =
            sor::mean_knn_distances(input.points, static_cast<int>(k), ctx.threads);
        const sor::Cut cut = sor::pcl_cut(d, sor::count_finite(input.points), std_mul);
        Cloud out = input.empty_like(input.size());
        for (size_t i = 0; i < input.size(); ++i)
            if (sor::pcl_inlier(d[i], cut.threshold)) out.push_from(input, i);
        return out;
    }
};

PCB_REGISTER_FILTER("sor", Sor, 1,
                    "statistical outlier removal, PCL's semantics on our exact grid kNN: drops "
                    "points whose mean distance to k neighbours exceeds mean + std_mul * std",
                    param("k", 50, at_least(1),
                          "neighbours averaged per point, the point itself excluded (PCL MeanK)",
                          "points"),
                    param("std_mul", 1.0, any(),
                          "threshold = mean + std_mul * sample std of the mean distances, in "
                          "standard deviations (PCL StddevMulThresh)"));

}  // namespace
}  // namespace pcb
