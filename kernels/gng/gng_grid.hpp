// Uniform grid over the signals' bounding box for GNG's two-nearest-neuron search (Fišer, Faigl
// & Kulich 2013). Each cell holds its neurons' ids and positions (gng_cells.hpp), so a move
// across a cell border, an insertion and a removal are O(1).
//
// Exact search: the signal's cell, then the cells at Chebyshev distance r = 1, 2, ... around it.
// A neuron is stored in the cell its position falls in, clamped to the grid (a neuron can round
// an ulp out of the box; clamped, it only lies farther from the cells beyond). A cell is skipped,
// and the search stops after ring r, only when a certified lower bound b on the distance from the
// signal to anything in the cell (outside the visited block) satisfies b^2 > d2_second (1 + 1e-5):
// the margin covers the float rounding of sq_dist (relative error < 4e-7), and b is shrunk by
// 1e-12 of the grid's coordinate magnitude for the double rounding of cell assignment. Whatever
// is skipped could neither beat nor tie the current second, so the result is the lexicographic
// (sq_dist, index) minimum a linear scan finds. Nearly every search ends after ring 1, whose
// cells are enumerated as a product of the per-axis offsets that can still matter.
//
// Adaptation: the grid is rebuilt each time the network has grown by kGrowth = 1.5 since the last
// build (Fišer et al. enlarge theirs by a factor when the neuron density passes a threshold). The
// cell edge is chosen so that occupied cells hold ~kPerCell neurons on average, counted on the
// current neurons (a scan's neurons lie on surfaces, so a volume density would leave most cells
// empty); kPerCell = 6 was the fastest of 2..12 on a room_scan view. Cells are capped at
// kMaxCells.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "core/types.hpp"
#include "kernels/gng/gng_cells.hpp"

namespace pcb::gng_detail {

struct NearestTwo {
    uint32_t first = UINT32_MAX, second = UINT32_MAX;
    float d2_first = 0.f, d2_second = 0.f;
};

class GngGrid {
public:
    static constexpr double kGrowth = 1.5;
    static constexpr double kPerCell = 6.0;
    static constexpr double kMaxCells = 1 << 22;

    /// A grid over the box [lo, hi], one cell until the first rebuild.
    GngGrid(const Vec3f& lo, const Vec3f& hi);
    /// Chooses the cell edge for neurons 0..n-1 (all there are) and reinserts them.
    void rebuild(size_t n);
    /// True when pos.size() calls for a rebuild.
    bool wants_rebuild(size_t neurons) const { return neurons >= rebuild_at_; }

    void insert(uint32_t id, const Vec3f& p);
    void update(uint32_t id, const Vec3f& p);  // neuron id moves to p
    Vec3f position(uint32_t id) const { return lists_.position(id); }
    void prefetch(uint32_t id) const { lists_.prefetch(id); }
    std::vector<Vec3f> positions(size_t n) const;  // of neurons 0..n-1
    void remove(uint32_t id);
    void rename(uint32_t from, uint32_t to);  // neuron `from` takes the free id `to`

    /// The two nearest of the >= 2 neurons stored.
    NearestTwo nearest_two(const Vec3f& x) const;
    size_t cells() const { return lists_.cells(); }
    double cell_m() const { return cell_m_; }

private:
    void set_cell(double cell_m);
    uint32_t cell_of(const Vec3f& p) const {
        return static_cast<uint32_t>(
            (static_cast<size_t>(axis_cell(2, p.z())) * dim_[1] + axis_cell(1, p.y())) * dim_[0] +
            axis_cell(0, p.x()));
    }
    struct Query;
    int axis_cell(int axis, double v) const {  // clamped: neurons may round out of the box
        const double t = (v - lo_[axis]) * inv_cell_;
        return t < 1.0 ? 0 : t >= dim_[axis] ? dim_[axis] - 1 : static_cast<int>(t);
    }
    // Lower bound on |v - u| over u in the slab of `cell` along `axis`.
    double axis_gap(int axis, int cell, double v) const {
        const double a = lo_[axis] + cell * cell_m_, b = a + cell_m_;
        const double gap = (a > v ? a - v : v > b ? v - b : 0.0) - slack_;
        return gap > 0.0 ? gap : 0.0;
    }
    double block_bound(const std::array<int, 3>& c, int r, const double* x) const;
    size_t occupied(const std::vector<Vec3f>& pos, double cell_m) const;

    std::array<double, 3> lo_{}, extent_{};
    std::array<int, 3> dim_{1, 1, 1};
    double cell_m_ = 1.0, inv_cell_ = 1.0, slack_ = 0.0;
    size_t rebuild_at_ = 3;
    CellLists lists_;
};

}  // namespace pcb::gng_detail
