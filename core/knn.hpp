// Nearest-neighbour index over float points (nanoflann k-d tree over a Morton-sorted copy).
// Distances handed out are recomputed in double from the found index, so metric sums do not inherit
// float rounding of the squared distance.
#pragma once

#include <memory>
#include <vector>

#include "core/types.hpp"

namespace pcb {

class KdTree;
std::vector<double> nn_distances(const std::vector<Vec3f>& queries, const KdTree& target,
                                 int threads, const KdTree* queries_tree);

class KdTree {
public:
    explicit KdTree(const std::vector<Vec3f>& points);  // keeps a reference: points must outlive
    ~KdTree();
    KdTree(const KdTree&) = delete;
    KdTree& operator=(const KdTree&) = delete;

    /// Index of the nearest point to q (ties: whichever nanoflann visits first).
    size_t nearest(const Vec3f& q) const;
    /// Same, starting the search from candidate `hint` (any index; a near one makes it faster).
    size_t nearest_from(const Vec3f& q, size_t hint) const;
    /// Indices of the k nearest points, nearest first.
    std::vector<size_t> knn(const Vec3f& q, size_t k) const;
    /// Indices of the points within distance r of q (||p - q|| <= r, checked in double), sorted.
    std::vector<size_t> within(const Vec3f& q, double r) const;
    size_t size() const { return points_.size(); }
    /// The indexed points' indices along the Morton curve the tree was built on.
    const std::vector<uint32_t>& curve_order() const;
    const Vec3f& point(size_t i) const { return points_[i]; }

private:
    friend std::vector<double> nn_distances(const std::vector<Vec3f>&, const KdTree&, int,
                                            const KdTree*);
    struct Impl;
    const std::vector<Vec3f>& points_;
    std::unique_ptr<Impl> impl_;
};

/// For every query point, the Euclidean distance (double) to its nearest point in `target`.
/// Parallel over `threads` threads; the result does not depend on the thread count.
/// `queries_tree`, a tree over the same `queries`, saves sorting them again.
std::vector<double> nn_distances(const std::vector<Vec3f>& queries, const KdTree& target,
                                 int threads = 1, const KdTree* queries_tree = nullptr);

}  // namespace pcb
