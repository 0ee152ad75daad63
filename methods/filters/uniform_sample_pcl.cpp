// uniform_sample_pcl: PCL 1.13's UniformSampling (filters/impl/uniform_sampling.hpp): world-
// aligned cells of edge radius_m (PCL's float cell rule, as VoxelGrid's), and in each occupied
// cell the input point nearest the cell centre is kept (a real input point, not a centroid).
// PCL compares float squared distances of 4-vectors whose w components differ by 1, so the
// distances carry +1 and near ties (within ~1e-7 m^2) go to the earlier point. UniformSampling
// is a Filter, not a FilterIndices: the kept points are found as the complement of its removed
// indices, which gives every field of the input and input order (PCL's own output order is its
// hash map's). Non-finite points are removed. PCL has no overflow test (its int cell index
// wraps silently): a radius that gives more than INT32_MAX cells is refused.
#include <pcl/filters/uniform_sampling.h>

#include <cmath>
#include <cstdint>
#include <limits>

#include "core/convert_pcl.hpp"
#include "core/error.hpp"
#include "core/registry.hpp"
#include "methods/filters/filter_util.hpp"

namespace pcb {
namespace {

// PCL's cell numbers: int(floor(p * inv)) per axis, index over (max_b - min_b + 1) cells.
void check_cell_count(const Cloud& input, double radius_m) {
    Vec3f lo, hi;
    if (!finite_bounds(input.points, lo, hi))
        throw Error("uniform_sample_pcl: the cloud has no finite point");
    const float inv = 1.0f / static_cast<float>(radius_m), limit = 2147483648.0f;
    double cells = 1.0;
    for (int d = 0; d < 3; ++d) {
        const float a = std::floor(lo[d] * inv), b = std::floor(hi[d] * inv);
        if (!(std::abs(a) < limit && std::abs(b) < limit)) cells = INFINITY;
        cells *= static_cast<double>(b) - static_cast<double>(a) + 1.0;
    }
    if (!(cells <= static_cast<double>(std::numeric_limits<int32_t>::max())))
        throw Error("uniform_sample_pcl: radius_m = " + std::to_string(radius_m) +
                    " gives more cells than PCL's int32 cell index allows for this cloud's "
                    "extent; use a larger radius_m");
}

struct UniformSamplePcl final : CloudStage {
    double radius_m;
    explicit UniformSamplePcl(const Params& p) : radius_m(p.real("radius_m")) {
        if (static_cast<float>(radius_m) <= 0.f)  // > 0 as a double (schema), 0 as a float
            throw Error("uniform_sample_pcl: radius_m must be positive, got " +
                        std::to_string(radius_m));
    }

    Cloud apply(const Cloud& input, Context&) const override {
        if (input.empty()) throw Error("uniform_sample_pcl: empty input cloud");
        check_cell_count(input, radius_m);
        auto pc = to_pcl_xyz(input);
        pc->is_dense = false;  // let PCL remove non-finite points (into the removed indices)
        pcl::UniformSampling<pcl::PointXYZ> sampler(true);  // extract removed indices
        sampler.setInputCloud(pc);
        sampler.setRadiusSearch(radius_m);
        pcl::PointCloud<pcl::PointXYZ> kept;
        sampler.filter(kept);
        std::vector<bool> removed(input.size(), false);
        for (const auto i : *sampler.getRemovedIndices()) removed[static_cast<size_t>(i)] = true;
        Cloud out = input.empty_like(kept.size());
        for (size_t i = 0; i < input.size(); ++i)
            if (!removed[i]) out.push_from(input, i);
        if (out.size() != kept.size())
            throw Error("uniform_sample_pcl: kept and removed indices of PCL disagree");
        return out;
    }
};

PCB_REGISTER_FILTER("uniform_sample_pcl", UniformSamplePcl, 1,
                    "PCL UniformSampling: per occupied cell the input point nearest its centre",
                    param("radius_m", 0.01, positive(), "cell edge length (PCL's search radius)",
                          "m"));

}  // namespace
}  // namespace pcb
