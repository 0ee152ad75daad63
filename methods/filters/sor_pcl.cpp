// sor_pcl: PCL 1.13's StatisticalOutlierRemoval<PointXYZ> (single-threaded; k-d tree by FLANN),
// the peer of `sor`. Kept points in input order with every optional field (PCL sees positions
// only; the fields come from the input by index). Points with a non-finite coordinate are left
// out of PCL's tree (is_dense = false) and kept, as PCL does.
#include <pcl/filters/statistical_outlier_removal.h>

#include "core/convert_pcl.hpp"
#include "core/registry.hpp"
#include "kernels/sor/sor_kernel.hpp"

namespace pcb {
namespace {

struct SorPcl final : CloudStage {
    int64_t k;
    double std_mul;
    explicit SorPcl(const Params& p) : k(p.integer("k")), std_mul(p.real("std_mul")) {}

    Cloud apply(const Cloud& input, Context&) const override {
        sor::check_input("sor_pcl", input, k);  // PCL reads past its results when k + 1 > N
        auto pc = to_pcl_xyz(input);
        pc->is_dense = sor::count_finite(input.points) == input.size();
        pcl::StatisticalOutlierRemoval<pcl::PointXYZ> filter;
        filter.setInputCloud(pc);
        filter.setMeanK(static_cast<int>(k));
        filter.setStddevMulThresh(std_mul);
        pcl::Indices kept;
        filter.filter(kept);  // ascending input indices
        Cloud out = input.empty_like(kept.size());
        for (const auto i : kept) out.push_from(input, static_cast<size_t>(i));
        return out;
    }
};

PCB_REGISTER_FILTER("sor_pcl", SorPcl, 1,
                    "PCL StatisticalOutlierRemoval: drops points whose mean distance to k "
                    "neighbours exceeds mean + std_mul * std (single-threaded)",
                    param("k", 50, at_least(1), "neighbours averaged per point (PCL MeanK)",
                          "points"),
                    param("std_mul", 1.0, any(),
                          "threshold = mean + std_mul * sample std, in standard deviations "
                          "(PCL StddevMulThresh)"));

}  // namespace
}  // namespace pcb
