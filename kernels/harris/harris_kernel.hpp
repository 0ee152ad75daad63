// Our Harris3D kernel with PCL 1.13's definition (HarrisKeypoint3D, impl/harris_3d.hpp):
// - neighbours of a point: the finite points whose float squared distance (x, y, z summed in that
//   order, as FLANN's L2_Simple) is < float(r^2), the point itself included (FLANN's strict test);
// - normal covariance C of a point: the mean of n n^T over the neighbours whose normal is finite
//   (PCL's calculateNormalCovar, uncentred), in float; no such neighbour: C = 0;
// - responses, in float, PCL's formulas verbatim: harris = 0.04 + det C - 0.04 tr(C)^2,
//   noble = det C / tr C, lowe = det C / tr(C)^2; tomasi = the smallest eigenvalue of C, in
//   double (Eigen's closed form) where PCL's eigen33 works in float: on near-planar covariances
//   the two small eigenvalues nearly coincide and float's cubic loses ~sqrt(eps) there (PCL's
//   tomasi is off by up to ~1.5e-4 on such points, and its "det below epsilon: 0" rule zeroes
//   others), so ours follows the exact eigenvalue and PCL's to its float error; 0 where tr C = 0
//   or the point is not finite;
// - non-maximum suppression: a finite point whose response is finite and >= threshold is kept
//   when no neighbour within r has a larger response (equal responses all survive).
// The one difference from PCL: its sums run over FLANN's sorted-by-distance neighbour list, ours
// over the grid's order in 8 interleaved partial sums (fixed, so the result does not depend on
// threads); the covariances differ by float rounding only (tests/test_harris_kernel.cpp).
// Known, not yet fixed (found in review 2026-12-24; fixing changes detections at rare ties, so it
// waits for the next regeneration of the reports that use harris3d, with a version bump):
// PCL's setRadius takes a float, so its test is d^2 < float(double(float(r))^2), one float ulp
// above ours for r = 0.05, 0.1, 0.2, 0.4, 0.9 (a pair at exactly float(r^2) is PCL's neighbour,
// not ours: on a 0.01 m lattice at r = 0.05, 599 of 900 responses differ by up to 3e-3); and a
// normal counts as defined here when all three components are finite, in PCL when normal_x is.
// The speed comes from the radius grid (kernels/common/radius_grid.hpp, no neighbour list built
// or sorted) and from sharing: the covariances are a function of the surface (points + normals)
// and r only, so one Surface serves every response (methods/detectors/harris3d.cpp memoises it:
// Harris, Noble and Tomasi on one view compute the covariances once). PCL-free; PCL's own is
// `harris3d_pcl`, the peer.
#pragma once

#include <cstdint>
#include <vector>

#include "core/types.hpp"
#include "kernels/common/radius_grid.hpp"

namespace pcb::harris {

enum class Response { harris, noble, lowe, tomasi };

/// The normal covariances of every point of a surface at one radius, and the grid that found
/// them (kept for the non-maximum suppression).
class Surface {
public:
    /// `normals` beside `points` (same size; non-finite where undefined). Throws pcb::Error for
    /// mismatched sizes, a radius that is not positive and finite, or 2^32 points or more.
    Surface(const std::vector<Vec3f>& points, const std::vector<Vec3f>& normals, double radius_m,
            int threads);

    size_t size() const { return n_; }

    /// The response of every point, in input order (PCL's formulas; 0 where tr C = 0 or the point
    /// is not finite). The same for any thread count.
    std::vector<float> response(Response which) const;

    /// The input indices, ascending, of the points kept by PCL's non-maximum suppression of
    /// `response` (input order, one per point) within the radius.
    std::vector<uint32_t> local_maxima(const std::vector<float>& response, float threshold,
                                       int threads) const;

    /// The covariance of input point i as PCL's coefficients xx, xy, xz, yy, yz, zz (0 for a
    /// non-finite point). Exposed for the tests.
    void covariance(size_t i, float c[6]) const;

private:
    size_t n_ = 0;
    RadiusGrid grid_;
    std::vector<float> cov_;  // 6 per input point
};

}  // namespace pcb::harris
