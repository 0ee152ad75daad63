// Our SHOT kernel (Tombari et al., ECCV 2010; colour: ICIP 2011) with PCL 1.13's definition
// (SHOTEstimation / SHOTColorEstimation, impl/shot.hpp, and SHOTLocalReferenceFrameEstimation,
// impl/shot_lrf.hpp):
// - neighbours of a query: the surface points whose float squared distance (x, y, z summed in
//   that order, as FLANN's L2_Simple) is < float(r^2) (FLANN's strict test);
// - local reference frame at the query, radius R_lrf: over the neighbours that are not a copy of
//   the query (all three coordinates equal), the covariance of the float differences in double,
//   each weighted by R_lrf - |d|, divided by the weights' sum; Eigen's SelfAdjointEigenSolver;
//   x = the eigenvector of the largest eigenvalue, z = of the smallest, each turned towards the
//   majority of the differences (a tie broken by the five neighbours around the median of the
//   distance-sorted list, as PCL), y = z x x in float; fewer than 5 such neighbours, or
//   non-finite eigenvalues: no frame (a NaN row);
// - histogram, radius R: fewer than 5 neighbours (the query's own point included) gives a NaN
//   row; otherwise each neighbour at a non-zero distance votes with PCL's quadrilinear
//   interpolation — 32 spatial volumes (8 azimuth sectors x 2 elevations x 2 radial shells) x 11
//   values of the cosine between its normal and the frame's z (10 bins, PCL's indexing) — and,
//   for SHOTRGB, 32 x 31 values of its CIELab L1 colour distance to the query's colour (PCL's
//   RGB2CIELAB with its look-up tables; pure white, where PCL reads one past the end of its table,
//   gets the table's last entry, L = 100); the row is then divided by its L2 norm. The maths is
//   PCL's line for line (float projections, double angles, float bins), so rows agree to float
//   rounding; the sums run in the grid's order, not FLANN's sorted order. On exactly degenerate
//   neighbourhoods (a synthetic lattice whose differences project to exactly 0 on an axis, or
//   equal eigenvalues) that order can flip a frame axis relative to PCL's (found in review: 23 of
//   229 rows of a checkerboard lattice); measured scans' noise makes such ties improbable (none
//   on the test crops).
// The speed comes from the radius grid (kernels/common/radius_grid.hpp: no neighbour list built or
// sorted by a k-d tree; sorted only in the rare tie of the frame's sign), one neighbour pass
// serving the frame and the histogram when R_lrf = R (PCL searches twice), the CIELab colours
// converted once per surface point instead of once per neighbour and query, and sharing: a
// Surface (grid, normals, colours) depends on the points, normals, colours and R only, so
// methods/descriptors/shot.cpp keeps it for every run that describes one view. Threads split the
// queries; each row is computed alone, so the result does not depend on them. PCL-free; PCL's own
// are `shot_pcl` and `shot_color_pcl`, the peers.
#pragma once

#include <cstdint>
#include <vector>

#include "core/types.hpp"
#include "kernels/common/radius_grid.hpp"

namespace pcb::shot {

constexpr int kSectors = 32;     // spatial volumes
constexpr int kShapeBins = 10;   // PCL's nr_shape_bins_: a volume holds kShapeBins + 1 values
constexpr int kColourBins = 30;  // PCL's nr_color_bins_
constexpr int kShapeDim = kSectors * (kShapeBins + 1);                // 352
constexpr int kColourDim = kShapeDim + kSectors * (kColourBins + 1);  // 1344

/// A search surface at one radius: the grid, the unit normals and (for SHOTRGB) the normalised
/// CIELab colours (L / 100, a / 120, b / 120) in the grid's order.
struct Surface {
    RadiusGrid grid;
    std::vector<float> nx, ny, nz;
    std::vector<float> L, A, B;  // empty without colours
    bool has_colour() const { return !L.empty(); }
    size_t bytes() const;
};

/// `normals` (finite, one per point) and `colours` (one per point, or null) beside `points`.
/// Throws pcb::Error for mismatched sizes, a non-finite normal, or a radius that is not
/// positive and finite.
Surface make_surface(const std::vector<Vec3f>& points, const std::vector<Vec3f>& normals,
                     const std::vector<Rgb8>* colours, double r);

/// Rows of the queries (kShapeDim values each, or kColourDim with `query_colours`, which then
/// needs a surface with colours), frames from `lrf` (radius R_lrf) and histograms from `surface`
/// (radius R); both may be the same object. NaN rows where PCL's are NaN: no frame, fewer than 5
/// neighbours, or a histogram with no vote (0 / 0).
std::vector<float> describe(const Surface& lrf, const Surface& surface,
                            const std::vector<Vec3f>& queries,
                            const std::vector<Rgb8>* query_colours, int threads);

/// PCL's SHOTLocalReferenceFrameEstimation at q over `lrf` (rows x, y, z); false: undefined.
bool local_frame(const Surface& lrf, const Vec3f& q, float rf[9]);

/// PCL's RGB2CIELAB (sRGB and f(t) look-up tables, D65 white, clamped), not normalised.
void rgb_to_lab(uint8_t r, uint8_t g, uint8_t b, float& L, float& A, float& B);

}  // namespace pcb::shot
