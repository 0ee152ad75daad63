// Pool functions: combine per-run sufficient statistics into the value over all points of all
// runs (docs/metrics.md "Aggregation over several shapes": `pooled` variants).
#pragma once

#include "core/registry.hpp"

namespace pcb {

/// sum / n over all runs (stats "sum", "n").
double pool_mean(const std::vector<std::map<std::string, double>>& runs);
/// Population std over all runs' points (stats "sum", "sumsq", "n").
double pool_std(const std::vector<std::map<std::string, double>>& runs);
/// 1/2 (sum_p / n_p + sum_g / n_g) over all runs (stats "sum_p", "n_p", "sum_g", "n_g").
double pool_two_way_mean(const std::vector<std::map<std::string, double>>& runs);
/// F from pooled precision hits_p / n_p and recall hits_g / n_g.
double pool_fscore(const std::vector<std::map<std::string, double>>& runs);
/// Ratio of two pooled sums: sum(num) / sum(den) for the named stats.
PoolFn pool_ratio(std::string num, std::string den);

/// Population std of v (two passes: sumsq/n - mean^2 loses digits when std << mean).
double population_std(const std::vector<double>& v);

/// Stats of a sample for pool_mean / pool_std.
std::map<std::string, double> moment_stats(const std::vector<double>& v);

}  // namespace pcb
