// normals: our normals kernel (kernels/normals: PCL 1.13's NormalEstimationOMP definition, the
// least-squares plane of the points within radius_m by PCL's eigen33, flipped towards the
// viewpoint, the sensor at the view's origin by default; neighbours found on a uniform grid, no
// neighbour list sorted). The same stage as `normals_pcl` (its peer, PCL's own code): it replaces
// normals the cloud carries; a point with fewer than 3 neighbours has no normal: `undefined` =
// drop removes it (counted "dropped"), keep leaves a NaN normal. Non-finite points are dropped
// either way. The normals differ from PCL's by float rounding only (the covariance sums run in
// another order; tests/test_normals_kernel.cpp measures it). Each point is independent, so the
// result does not depend on the thread count.
#include "core/error.hpp"
#include "core/registry.hpp"
#include "kernels/normals/normals_kernel.hpp"
#include "methods/filters/filter_util.hpp"

namespace pcb {
namespace {

struct Normals final : CloudStage {
    double radius;
    Vec3f viewpoint;
    bool drop;
    explicit Normals(const Params& p)
        : radius(p.real("radius_m")),
          viewpoint(static_cast<float>(p.real("viewpoint_x_m")),
                    static_cast<float>(p.real("viewpoint_y_m")),
                    static_cast<float>(p.real("viewpoint_z_m"))),
          drop(p.str("undefined") == "drop") {}

    Cloud apply(const Cloud& input, Context& ctx) const override {
        return normals_stage("normals", input, drop, ctx.counts, [&](const Cloud& finite) {
            return normals::estimate(finite.points, radius, viewpoint, ctx.threads).normals;
        });
    }
};

PCB_REGISTER_FILTER(
    "normals", Normals, 1,
    "our normals kernel (PCL NormalEstimationOMP's definition, grid neighbours): a normal for "
    "every point (radius fit, towards the viewpoint)",
    param("radius_m", 0.1, positive(),
          "neighbourhood radius of the plane fit: points at float squared distance < r^2 "
          "(papers/000: 0.1)",
          "m"),
    param("viewpoint_x_m", 0.0, any(), "normals are flipped to face this point (x)", "m"),
    param("viewpoint_y_m", 0.0, any(), "viewpoint y", "m"),
    param("viewpoint_z_m", 0.0, any(), "viewpoint z (the sensor is at the origin of a view)", "m"),
    param("undefined", "drop", one_of({"drop", "keep"}),
          "points with fewer than 3 neighbours: drop them, or keep them with a NaN normal "
          "(as PCL, also where all neighbours coincide)"));

}  // namespace
}  // namespace pcb
