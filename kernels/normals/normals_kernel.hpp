// Our normal-estimation kernel with PCL 1.13's definition (NormalEstimationOMP +
// computePointNormal + computeMeanAndCovarianceMatrix + eigen33 + flipNormalTowardsViewpoint):
// - neighbours of a point: the finite points whose float squared distance, summed x, y, z in that
//   order as FLANN's L2_Simple does, is < float(r^2) (FLANN's strict radius test); the point
//   itself is one of them;
// - fewer than 3 neighbours (or a non-finite point): NaN normal and NaN curvature;
// - covariance as PCL's computeMeanAndCovarianceMatrix in float: offsets from the point itself
//   (PCL's K, the first neighbour FLANN returns, at distance 0), 9 float sums of x x, x y, x z,
//   y y, y z, z z, x, y, z, divided by the count, cov = E[ab] - E[a] E[b];
// - PCL's eigen33 (scale by the largest |coefficient|, closed-form roots, the largest cross
//   product of the rows of C - lambda0 I, divided by its length), verbatim in float: a
//   covariance that is exactly 0 (all neighbours coincide) gives PCL's NaN normal (0 / 0) and
//   curvature 0;
// - curvature |lambda0 / trace| (0 when the trace is 0), the normal flipped when
//   (viewpoint - p) . n < 0 in float.
// The one difference from PCL: its sums run over the neighbours in FLANN's sorted-by-distance
// order, ours in the grid's order, in 8 interleaved partial sums (fixed, so the result does not
// depend on threads); the covariances differ by float rounding only (tests/test_normals_kernel.cpp
// measures the angles). The speed comes from a uniform grid (cell r/2, points sorted by cell so
// that a z run of cells is one contiguous range) and a branch-free vectorisable candidate loop: no
// neighbour list is built or sorted.
// PCL-free: methods/filters/normals.cpp is the adapter; normals_pcl (PCL's) is the peer.
#pragma once

#include <vector>

#include "core/types.hpp"

namespace pcb::normals {

struct Result {
    std::vector<Vec3f> normals;    // unit, towards the viewpoint; NaN where undefined
    std::vector<float> curvature;  // PCL's surface variation; NaN where < 3 neighbours
};

/// Normals of every point of `points` over the plane fit of its neighbours within radius_m.
/// Each point is independent: the result does not depend on `threads` (bit for bit).
Result estimate(const std::vector<Vec3f>& points, double radius_m, const Vec3f& viewpoint,
                int threads);

/// PCL's solvePlaneParameters on a covariance (row-major 3x3, symmetric): eigen33's smallest
/// eigenvector (nx, ny, nz) and the curvature. Exposed for the tests.
void solve_plane(const float cov[9], float n[3], float& curvature);

}  // namespace pcb::normals
