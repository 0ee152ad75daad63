// Our FPFH kernel (Rusu et al., ICRA 2009) with PCL 1.13's definition (FPFHEstimationOMP):
// - neighbours of a point: the surface points whose float squared distance, summed x, y, z in
//   that order as FLANN's L2_Simple does, is < float(r^2) (FLANN's strict radius test); the
//   point itself is one of them;
// - SPFH(p): for each neighbour q != p (by index) PCL's computePairFeatures (Darboux frame of the
//   pair, source chosen by acos|n.d|; f1 = atan2(w.n2, u.n2), f2 = v.n2, f3 = u.d/|d|), binned
//   11 per feature with PCL's formulas (f1: floor(11 (f1 + pi) / 2pi), f2, f3: floor(11 (f + 1)
//   / 2), clamped), each bin holding 100 / (|N(p)| - 1) per pair; a pair with coincident points or
//   a zero d x u counts in |N(p)| but in no bin. Known, not yet fixed (review 2026-12-24): PCL's
//   FPFHEstimation::computePairFeatures ignores pcl::computePairFeatures' false and bins such a
//   pair at f = (0, 0, 0) (bins 5, 16, 27), so rows next to exactly duplicated points differ from
//   PCL's (a sphere with every point doubled: up to 0.45 per bin); measured views have no such
//   pairs. The fix (and the naive twin's) changes outputs, so it waits for the next regeneration
//   of the fpfh reports, with a version bump. Also: the vectorised pair loop casts t1..t3 to int
//   before its exact-path test, NaN for a coincident pair (undefined in C++, INT_MIN from x86's
//   cvttps2dq; the pair takes the exact path either way); a clamp before the cast stopped GCC
//   vectorising the loop (3x slower), so it is left as is;
// - FPFH(k): sum over the neighbours q of k with a non-zero distance of SPFH(q) / d^2(k, q), each
//   11-bin part scaled to sum to 100 (a part with sum 0 stays 0).
// The speed comes from a uniform grid (cell r/2, points sorted by cell so that a z run of cells is
// one contiguous range, no neighbour list built or sorted), each unordered pair's features
// computed once for both of its points when both need an SPFH (the features are the same both
// ways, bit for bit, away from an acos tie), a vectorised pair loop (five dot products, one
// polynomial atan2, no acos; PCL's own maths for the pairs it cannot bin with certainty, see
// fpfh_kernel.cpp), integer bin counts (the result does not depend on threads or order), and SPFHs
// kept between calls on the same surface (SpfhTable).
// PCL-free: methods/descriptors/fpfh.cpp is the adapter; fpfh_pcl.cpp is PCL's, the peer.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <mutex>
#include <vector>

#include "core/types.hpp"
#include "kernels/common/radius_grid.hpp"

namespace pcb::fpfh {

constexpr int kBins = 11;
constexpr int kDim = 3 * kBins;

/// The shared radius grid (kernels/common/radius_grid.hpp) over a surface, with the normals in
/// the same cell order.
struct Grid : RadiusGrid {
    std::vector<float> nx, ny, nz;
};

Grid make_grid(const std::vector<Vec3f>& points, const std::vector<Vec3f>& normals, double r);

/// SPFH rows of one surface at one radius, made on demand and kept: calls that describe the same
/// surface (every detector's keypoints on one view) compute each point's SPFH once.
class SpfhTable {
public:
    SpfhTable(const std::vector<Vec3f>& points, const std::vector<Vec3f>& normals, double r);
    const Grid& grid() const { return grid_; }
    /// Makes the rows of the sorted points in `needed` (ascending, unique) that are missing.
    void ensure(const std::vector<uint32_t>& needed, int threads);
    /// The 33 values of sorted point i (valid after ensure).
    const float* row(uint32_t i) const { return spfh_.data() + size_t{i} * kDim; }
    size_t computed() const { return computed_; }  // rows made so far
    size_t pairs() const { return pairs_; }        // pair features computed so far
    size_t bytes() const;
    std::mutex& mutex() { return mutex_; }  // held by a caller around ensure() + reads

private:
    Grid grid_;
    std::vector<float> spfh_;
    std::vector<uint8_t> done_;
    size_t computed_ = 0, pairs_ = 0;
    std::mutex mutex_;
};

/// FPFH (33 values per row) of each query position over the table's surface, making the SPFHs it
/// needs. A query with no surface point within r gets a NaN row; one whose only neighbours are at
/// distance 0 gets zeros (PCL's behaviour; the adapter turns both into NaN).
std::vector<float> describe(SpfhTable& table, const std::vector<Vec3f>& queries, int threads);

/// PCL's computePairFeatures, verbatim maths in float (the exact path and the tests' twin).
/// Returns false for a degenerate pair (coincident points or d x u = 0).
bool pair_features(const float p1[3], const float n1[3], const float p2[3], const float n2[3],
                   float& f1, float& f2, float& f3);

/// PCL's binning of one pair's features: bin of f1 (0..10), f2 (11..21) and f3 (22..32).
void pair_bins(float f1, float f2, float f3, int bins[3]);

namespace detail {  // the fast pair loop, exposed for its tests
constexpr uint32_t kExact = 1u << 31, kOut = 1u << 30;
/// atan2(y, x) by a polynomial, to about 1e-5 rad.
float fast_atan2(float y, float x);
/// For each candidate (bx[i], ..., bnz[i]) of source (p, n): kOut when not within float r2 of p,
/// kExact when the fast decisions are not certain, else the three bins b1 | b2 << 8 | b3 << 16
/// that pair_features + pair_bins give (p = P1).
void pair_codes(const float p[3], const float n[3], float r2, size_t m, const float* bx,
                const float* by, const float* bz, const float* bnx, const float* bny,
                const float* bnz, uint32_t* code);
}  // namespace detail

}  // namespace pcb::fpfh
