// fpfh: our FPFH kernel (kernels/fpfh/fpfh_kernel.hpp), PCL 1.13's definition (FPFHEstimationOMP,
// Rusu et al., ICRA 2009): 33 bins, 11 per angle f1, f2, f3, described at the keypoint positions
// over the search surface (descriptor_common.hpp's conventions: the finite input points with a
// defined normal). PCL's own is `fpfh_pcl`, the peer; they agree to float rounding of the sums
// (tests/test_fpfh.cpp, benchmarks/bench_fpfh.cpp).
//
// SPFHs are shared: the SPFH of a surface point is a function of the surface and the radius only,
// so the SPFHs of one surface (the same points and normals, bit for bit) at one radius are kept
// in a process-wide memo and each is computed once for every run that describes that surface
// (every detector's keypoints on one view). The result is the same with or without the memo, and
// does not depend on threads (integer bin counts).
#include <memory>
#include <string>

#include "core/error.hpp"
#include "core/memo.hpp"
#include "core/registry.hpp"
#include "kernels/fpfh/fpfh_kernel.hpp"
#include "methods/common/surface_key.hpp"
#include "methods/descriptors/describe_util.hpp"

namespace pcb {
namespace {

using TablePtr = std::shared_ptr<fpfh::SpfhTable>;

Memo<std::string, TablePtr>& tables() {
    static Memo<std::string, TablePtr> memo(6);  // a pair's two views, a few pairs in flight
    return memo;
}

struct Fpfh final : Descriptor {
    double radius_m, normal_radius_m;
    explicit Fpfh(const Params& p)
        : radius_m(p.real("radius_m")), normal_radius_m(p.real("normal_radius_m")) {}

    Features describe(const Cloud& cloud, const Keypoints& kp, Context& ctx) const override {
        check_describe_input("fpfh", cloud, kp);
        Features out = nan_features("fpfh", fpfh::kDim, kp.size());
        if (kp.size() == 0) return out;
        const auto normals = unit_normals(cloud, normal_radius_m, ctx.threads);
        // The search surface and each input point's place on it.
        const std::vector<int64_t> of_input = surface_indices(cloud, &normals);
        std::vector<Vec3f> pts, nrm;
        for (size_t i = 0; i < cloud.size(); ++i)
            if (of_input[i] >= 0) pts.push_back(cloud.points[i]), nrm.push_back(normals[i]);
        if (pts.empty()) return out;
        // Keypoints described: a finite position whose source point (or, for source_index -1,
        // the nearest surface point) has a defined normal.
        std::vector<size_t> which;
        for (size_t k = 0; k < kp.size(); ++k) {
            if (!is_finite(kp.points[k])) continue;
            const int64_t src = kp.source_index[k];
            if (src >= 0 && of_input[static_cast<size_t>(src)] < 0) continue;
            which.push_back(k);  // source_index -1: the nearest surface point has a normal
        }
        if (which.empty()) return out;
        std::vector<Vec3f> queries;
        queries.reserve(which.size());
        for (const size_t k : which) queries.push_back(kp.points[k]);

        const TablePtr table = *tables().get(surface_key(pts, nrm, radius_m), [&] {
            return std::make_shared<fpfh::SpfhTable>(pts, nrm, radius_m);
        });
        std::vector<float> rows;
        {
            std::lock_guard<std::mutex> lock(table->mutex());
            rows = fpfh::describe(*table, queries, ctx.threads);
        }
        for (size_t j = 0; j < which.size(); ++j)
            std::copy(rows.begin() + static_cast<std::ptrdiff_t>(j * fpfh::kDim),
                      rows.begin() + static_cast<std::ptrdiff_t>((j + 1) * fpfh::kDim),
                      out.data.begin() + static_cast<std::ptrdiff_t>(which[j] * fpfh::kDim));
        nan_zero_rows(out);  // no neighbour but itself: zeros, as PCL's
        nan_incomplete_rows(out);
        return out;
    }
};

PCB_REGISTER_DESCRIPTOR(
    "fpfh", Fpfh, 2,
    "our FPFH kernel (PCL's definition, SPFHs shared between runs on one surface): 33-bin Fast "
    "Point Feature Histogram at each keypoint",
    param("radius_m", 0.25, positive(), "feature radius: neighbours whose SPFH enter the FPFH",
          "m"),
    normal_radius_param());

}  // namespace
}  // namespace pcb
