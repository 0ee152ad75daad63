// Exact minimum-cost assignment (Hungarian method, shortest augmenting paths with potentials,
// O(n^3); the formulation of Jonker & Volgenant / e-maxx) on a dense Euclidean cost matrix. The
// brute-force twin of metrics/emd_auction.cpp for tests and benchmarks; header-only.
#pragma once

#include <cmath>
#include <limits>
#include <vector>

#include "core/types.hpp"

namespace pcb::test {

/// Optimal mean Euclidean distance over bijections P -> G (|P| = |G|).
inline double exact_emd(const std::vector<Vec3f>& p, const std::vector<Vec3f>& g) {
    const size_t n = p.size();
    const double inf = std::numeric_limits<double>::infinity();
    std::vector<double> u(n + 1, 0), v(n + 1, 0), minv(n + 1);
    std::vector<size_t> match(n + 1, 0), way(n + 1, 0);  // match[j] = row matched to column j
    std::vector<char> used(n + 1);
    auto cost = [&](size_t i, size_t j) {
        return (p[i - 1].cast<double>() - g[j - 1].cast<double>()).norm();
    };
    for (size_t i = 1; i <= n; ++i) {
        match[0] = i;
        size_t j0 = 0;
        std::fill(minv.begin(), minv.end(), inf);
        std::fill(used.begin(), used.end(), 0);
        do {
            used[j0] = 1;
            const size_t i0 = match[j0];
            double delta = inf;
            size_t j1 = 0;
            for (size_t j = 1; j <= n; ++j) {
                if (used[j]) continue;
                const double cur = cost(i0, j) - u[i0] - v[j];
                if (cur < minv[j]) minv[j] = cur, way[j] = j0;
                if (minv[j] < delta) delta = minv[j], j1 = j;
            }
            for (size_t j = 0; j <= n; ++j) {
                if (used[j]) {
                    u[match[j]] += delta, v[j] -= delta;
                } else {
                    minv[j] -= delta;
                }
            }
            j0 = j1;
        } while (match[j0] != 0);
        do {
            const size_t j1 = way[j0];
            match[j0] = match[j1];
            j0 = j1;
        } while (j0);
    }
    double total = 0;
    for (size_t j = 1; j <= n; ++j) total += cost(match[j], j);
    return total / static_cast<double>(n);
}

}  // namespace pcb::test
