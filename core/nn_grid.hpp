// Both directional nearest-neighbour distances between two point sets (Chamfer / F-score), on
// uniform grids: bitwise the values nn_distances gives with k-d trees over both sets.
#pragma once

#include <vector>

#include "core/types.hpp"

namespace pcb {

/// d(p, G) for every p in `p` and d(g, P) for every g in `g` (Euclidean, double): the values of
/// nn_distances(p, KdTree(g), threads, &KdTree(p)) and nn_distances(g, KdTree(p), threads,
/// &KdTree(g)), bit for bit, found on uniform grids instead (see nn_grid.cpp). Both non-empty.
void two_way_nn_distances(const std::vector<Vec3f>& p, const std::vector<Vec3f>& g, int threads,
                          std::vector<double>& p_to_g, std::vector<double>& g_to_p);

}  // namespace pcb
