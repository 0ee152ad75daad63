// Surface distances between the method output P and the ground-truth points G (METRICS.md,
// "Surface distances"): chamfer_l1_avg and hausdorff. Distances in double from a k-d tree.
#include <algorithm>
#include <numeric>

#include "core/error.hpp"
#include "core/knn.hpp"
#include "core/registry.hpp"

namespace pcb {
namespace {

struct TwoWay {
    std::vector<double> p_to_g, g_to_p;
};

TwoWay two_way_distances(const MetricInput& in, const char* metric) {
    if (!in.pred || in.pred->empty())
        throw Error(std::string(metric) + ": the method output P is empty");
    if (!in.gt || in.gt->empty())
        throw Error(std::string(metric) + ": no ground-truth points G (the dataset gives none)");
    const KdTree g_tree(in.gt->points), p_tree(in.pred->points);
    return {nn_distances(in.pred->points, g_tree, in.threads),
            nn_distances(in.gt->points, p_tree, in.threads)};
}

double mean(const std::vector<double>& v) {
    return std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
}

std::map<std::string, double> chamfer_l1_avg(const MetricInput& in, const Params&) {
    const TwoWay d = two_way_distances(in, "chamfer_l1_avg");
    return {{"chamfer_l1_avg", 0.5 * (mean(d.p_to_g) + mean(d.g_to_p))}};
}

std::map<std::string, double> hausdorff(const MetricInput& in, const Params&) {
    const TwoWay d = two_way_distances(in, "hausdorff");
    return {{"hausdorff", std::max(*std::max_element(d.p_to_g.begin(), d.p_to_g.end()),
                                   *std::max_element(d.g_to_p.begin(), d.g_to_p.end()))}};
}

const bool registered_chamfer = Registry::get().add(
    MetricInfo{"chamfer_l1_avg",
               1,
               "1/2 [mean_p d(p,G) + mean_g d(g,P)], raw coordinates (default Chamfer distance)",
               {},
               {{"chamfer_l1_avg", Direction::lower, "cloud units", "symmetric mean NN distance"}},
               chamfer_l1_avg});

const bool registered_hausdorff = Registry::get().add(
    MetricInfo{"hausdorff",
               1,
               "max(max_p d(p,G), max_g d(g,P)) (not PU-GAN's sum of the two maxima)",
               {},
               {{"hausdorff", Direction::lower, "cloud units", "symmetric Hausdorff distance"}},
               hausdorff});

}  // namespace
}  // namespace pcb
