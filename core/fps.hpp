// Farthest point sampling (greedy: each pick is the point farthest from those already picked).
#pragma once

#include <cstddef>
#include <vector>

#include "core/types.hpp"

namespace pcb {

/// Indices of exactly n points of `points`, in pick order: first `start_index`, then repeatedly
/// the point whose distance to the picked set is largest. Distances are squared Euclidean in
/// double from the float coordinates; ties go to the lowest index, so the result is fully
/// deterministic. Once every distinct position is picked, the remaining picks are the unpicked
/// duplicates in index order (the count stays exact); a point with a NaN or infinite coordinate
/// is at +inf from every pick. A kd-tree (32-point leaves, each node holding its farthest
/// unpicked point) is built in O(N log N); a pick then visits only the nodes whose points it can
/// move closer: on evenly spread points about N·ln(n) point updates in all plus O(log N) nodes
/// per pick (the worst case stays O(N·n)); O(N) memory. Below 32 picks it makes one pass over all
/// points per pick instead, and only there `threads` > 1 splits each pass (worth it only for
/// large N); the result never depends on `threads`. Throws pcb::Error when n > points.size(), or
/// when start_index is out of range and n > 0.
std::vector<size_t> farthest_point_sample(const std::vector<Vec3f>& points, size_t n,
                                          size_t start_index = 0, int threads = 1);

}  // namespace pcb
