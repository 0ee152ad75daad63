// normals_pcl: estimates a normal for every point (methods/common/normals.hpp: PCL's
// NormalEstimationOMP, the least-squares plane of the points within radius_m, flipped towards
// the viewpoint — the sensor at the view's origin by default), replacing normals the cloud
// carries. This is the one filter that adds a field: put it after a preprocessing stage so that
// the detector, descriptor and the normal_err metric see normals of that stage's output (papers/000
// Fig. 2 estimates normals with r = 0.1 m on the raw and on the GNG cloud alike); the stage cache
// computes them once per view and preprocessing. A point with fewer than 3 neighbours has no
// normal: `undefined` = drop removes it (counted "dropped"), keep leaves a NaN normal (descriptors
// treat it as undefined). Non-finite points are dropped either way. Each point is independent, so
// the result does not depend on the thread count.
#include <cmath>

#include "core/error.hpp"
#include "core/registry.hpp"
#include "methods/common/normals.hpp"
#include "methods/filters/filter_util.hpp"

namespace pcb {
namespace {

struct NormalsPcl final : CloudStage {
    NormalOptions options;
    bool drop;
    explicit NormalsPcl(const Params& p)
        : options{p.real("radius_m"), Vec3f(static_cast<float>(p.real("viewpoint_x_m")),
                                            static_cast<float>(p.real("viewpoint_y_m")),
                                            static_cast<float>(p.real("viewpoint_z_m")))},
          drop(p.str("undefined") == "drop") {}

    Cloud apply(const Cloud& input, Context& ctx) const override {
        return normals_stage("normals_pcl", input, drop, ctx.counts, [&](const Cloud& finite) {
            return estimate_normals(finite, options, ctx.threads);
        });
    }
};

PCB_REGISTER_FILTER(
    "normals_pcl", NormalsPcl, 1,
    "PCL NormalEstimationOMP: a normal for every point (radius fit, towards the viewpoint)",
    param("radius_m", 0.1, positive(), "neighbourhood radius of the plane fit (papers/000: 0.1)",
          "m"),
    param("viewpoint_x_m", 0.0, any(), "normals are flipped to face this point (x)", "m"),
    param("viewpoint_y_m", 0.0, any(), "viewpoint y", "m"),
    param("viewpoint_z_m", 0.0, any(), "viewpoint z (the sensor is at the origin of a view)", "m"),
    param("undefined", "drop", one_of({"drop", "keep"}),
          "points with fewer than 3 neighbours: drop them, or keep them with a NaN normal"));

}  // namespace
}  // namespace pcb
