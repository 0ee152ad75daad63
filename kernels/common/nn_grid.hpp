// Exact nearest-neighbour distances from a uniform grid over the target points, for the metrics
// that need one NN per query point of whole clouds (Chamfer, F-score, Hausdorff: metrics/cache.cpp
// two_way_distances). The target's finite points are sorted by (z, y, x) cell (coordinates as
// structure of arrays): rows of cells along x are dense, the occupied cells of a row a sorted list,
// so a run of cells along x is one contiguous range of points and empty cells cost nothing. The
// cell edge is chosen for about 10 points per occupied cell (the fastest of 1-18 measured), on
// the points (a scan or a surface sample fills few cells of its box). A query visits its cell,
// then the rings of cells at Chebyshev distance 1, 2, ... around it, skipping a cell whose box lies
// at least the best distance away, and stops when everything outside the visited block lies at
// least that far: the distance is the exact minimum over the target of the double Euclidean
// distance (the bounds carry a slack for the rounding of cell assignment). Queries run in the
// order of their cells (cache), each independent, so the result does not depend on threads.
// Why not a k-d tree (core/knn.hpp): for whole-cloud queries the grid needs no tree build and no
// Morton sort of either cloud (two builds of 1M points: ~0.2 s against ~0.5 s), and a query reads
// at most 9 short ranges; Chamfer 1M vs 1M takes 0.67-0.76 s here against 0.86-1.07 s on our
// nanoflann path (benchmarks/bench_chamfer.cpp).
#pragma once

#include <cstdint>
#include <memory>
#include <mutex>
#include <utility>
#include <vector>

#include "core/types.hpp"

namespace pcb {

class KdTree;

class NnGrid {
public:
    /// Indexes the finite points of `target` (copied). Throws pcb::Error when none is finite or
    /// there are 2^32 points or more.
    explicit NnGrid(const std::vector<Vec3f>& target);
    ~NnGrid();
    NnGrid(const NnGrid&) = delete;
    NnGrid& operator=(const NnGrid&) = delete;

    /// For every query, the Euclidean distance (double) to its nearest target point; NaN for a
    /// non-finite query. Exact; the same for any thread count.
    std::vector<double> distances(const std::vector<Vec3f>& queries, int threads) const;

    double cell_m() const { return h_; }

private:
    // The 3x3x3 block of cells around cell c (clamped to the grid) as its non-empty row ranges,
    // the cell's own row first: shared by the queries of one cell.
    struct Block {
        struct Row {
            int64_t iy, iz;
            uint32_t b, e;
        };
        int64_t b0[3], b1[3];
        Row rows[9];
        int n = 0;
    };
    Block block(const int64_t c[3]) const;
    double nearest(const Vec3f& q, const int64_t c[3], const Block& blk) const;
    double far(const Vec3f& q, double best) const;
    // (p - lo) / h as a product with 1 / h, clamped to [0, dim - 1], truncated (its floor there):
    // within an ulp of the exact cell, which the bounds' slack covers.
    void cell_of(const Vec3f& p, int64_t c[3]) const {
        for (int a = 0; a < 3; ++a) {
            const double t = (double(p[a]) - lo_[a]) * inv_h_;
            c[a] = static_cast<int64_t>(t < 0.0 ? 0.0 : t > last_[a] ? last_[a] : t);
        }
    }

    std::pair<uint32_t, uint32_t> row_range(int64_t x0, int64_t x1, int64_t iy, int64_t iz) const;

    std::vector<float> x_, y_, z_;      // sorted by (z, y, x) cell, then padding
    std::vector<uint32_t> row_cells_;   // first occupied cell of each (y, z) row; size rows + 1
    std::vector<uint32_t> cell_x_;      // x of each occupied cell, ascending within a row
    std::vector<uint32_t> cell_start_;  // first sorted point of each occupied cell; + n
    double lo_[3] = {0, 0, 0}, h_ = 1.0, inv_h_ = 1.0, slack_ = 0.0;
    int64_t dims_[3] = {1, 1, 1};
    double last_[3] = {0, 0, 0};  // dims_ - 1
    // The k-d tree for far queries, built on the first (over a copy of the sorted points).
    mutable std::once_flag tree_once_;
    mutable std::vector<Vec3f> points_;
    mutable std::unique_ptr<KdTree> tree_;
};

}  // namespace pcb
