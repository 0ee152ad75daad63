// harris3d: our Harris3D kernel (kernels/harris/harris_kernel.hpp), PCL 1.13's definition
// (HarrisKeypoint3D): at each point the covariance C of the unit normals within radius_m
// (non-finite normals skipped) gives the response, PCL's formulas: harris = 0.04 + det C -
// 0.04 tr(C)^2 (PCL's k = 0.04, with its constant offset), noble = det C / tr C, lowe = det C /
// tr(C)^2, tomasi = smallest eigenvalue of C, curvature = the surface variation l0 / (l0 + l1 +
// l2) of the point covariance over normal_radius_m (our normals kernel, PCL's definition). All are
// unitless; a cube corner (three orthogonal faces) scores high, planes and ridges ~0. PCL's own
// is `harris3d_pcl`, the peer (it also offers `refine`); they agree to float rounding of the sums
// (tests/test_harris_kernel.cpp, benchmarks/bench_harris.cpp).
//
// Normals: the cloud's own when it has them, else PCL NormalEstimationOMP over normal_radius_m
// (methods/common/normals.hpp), as harris3d_pcl. non_max_suppression: a point whose response is
// >= threshold and no neighbour within radius_m has a larger one (equal responses all survive);
// without it every point with a response >= threshold. Source index: the detected input point;
// the output is sorted by it.
//
// Covariances are shared: they are a function of the surface (points + normals, bit for bit) and
// radius_m only, so they are kept in a process-wide memo and computed once for every response
// on one view (Harris, Noble, Tomasi and Lowe at one radius). The result is the same with or
// without the memo and for any thread count.
#include <cmath>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "core/error.hpp"
#include "core/memo.hpp"
#include "core/registry.hpp"
#include "kernels/harris/harris_kernel.hpp"
#include "kernels/normals/normals_kernel.hpp"
#include "methods/common/normals.hpp"
#include "methods/common/surface_key.hpp"
#include "methods/detectors/keypoint_util.hpp"

namespace pcb {
namespace {

Memo<std::string, harris::Surface>& surfaces() {
    static Memo<std::string, harris::Surface> memo(8);  // two views x two radii, pairs in flight
    return memo;
}

struct Harris3d final : Detector {
    static constexpr bool kSeedFree = true;  // no use of Context::seed
    std::string response;
    double radius_m, normal_radius_m, threshold;
    bool non_max_suppression;

    explicit Harris3d(const Params& p)
        : response(p.str("response")),
          radius_m(p.real("radius_m")),
          normal_radius_m(p.real("normal_radius_m")),
          threshold(p.real("threshold")),
          non_max_suppression(p.boolean("non_max_suppression")) {}

    Keypoints detect(const Cloud& input, Context& ctx) const override {
        const keypoints::FinitePart part = keypoints::finite_part(input, "harris3d");
        const std::vector<Vec3f>& pts = part.cloud.points;
        const std::vector<Vec3f> normals =
            normals_for(part.cloud, NormalOptions{normal_radius_m}, ctx.threads);
        const auto surface = surfaces().get(surface_key(pts, normals, radius_m), [&] {
            return harris::Surface(pts, normals, radius_m, ctx.threads);
        });
        std::vector<float> r;
        if (response == "curvature")
            r = normals::estimate(pts, normal_radius_m, Vec3f::Zero(), ctx.threads).curvature;
        else
            r = surface->response(response == "harris"  ? harris::Response::harris
                                  : response == "noble" ? harris::Response::noble
                                  : response == "lowe"  ? harris::Response::lowe
                                                        : harris::Response::tomasi);
        const auto t = static_cast<float>(threshold);  // PCL's threshold is a float
        std::vector<int64_t> at;
        std::vector<float> kept;
        const auto keep = [&](size_t i) {
            if (!std::isfinite(r[i]) || r[i] < t) return;
            at.push_back(part.source[i]);
            kept.push_back(r[i]);
        };
        if (non_max_suppression) {
            for (const uint32_t i : surface->local_maxima(r, t, ctx.threads)) keep(i);
        } else {
            for (size_t i = 0; i < pts.size(); ++i) keep(i);
        }
        return keypoints::keypoints_at(input, at, kept);
    }
};

const bool registered = register_method<DetectorFactory, Harris3d>(
    "harris3d", 2,
    "our Harris3D kernel (PCL HarrisKeypoint3D's definition, covariances shared between the "
    "responses on one view) on the covariance of the normals within radius_m",
    keypoints::harris_params(), __FILE__);

}  // namespace
}  // namespace pcb
