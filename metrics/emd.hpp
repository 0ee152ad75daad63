// Earth mover's distance between equal-size point sets (docs/metrics.md "EMD"): the minimum over
// bijections of the mean Euclidean distance, solved by Bertsekas' forward auction with epsilon
// scaling (bids found through a k-d tree with per-node minimum prices, metrics/emd_auction.cpp).
// The result carries a certified bound on its distance to the optimum: the duality gap (primal cost
// minus the dual value of the final prices), divided by N.
#pragma once

#include <vector>

#include "core/types.hpp"

namespace pcb {

struct EmdResult {
    double emd = 0;                   // (1/N) sum ||p_i - g_assignment[i]|| of the assignment found
    double gap = 0;                   // emd - (dual lower bound) / N >= emd - optimum >= 0
    std::vector<int32_t> assignment;  // P index -> G index
    int phases = 0;
    long long bids = 0;
};

/// Auction until the gap of the mean is at most gap_rel * emd (epsilon-complementary slackness);
/// `gap` is then certified by the dual of the final prices.
/// Throws pcb::Error when the sizes differ or a set is empty.
EmdResult emd_auction(const std::vector<Vec3f>& p, const std::vector<Vec3f>& g,
                      double gap_rel = 1e-6);

}  // namespace pcb
