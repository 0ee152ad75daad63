// Surface distances between the method output P and the ground-truth points G (docs/metrics.md,
// "Surface distances"): chamfer_l1_avg, chamfer_l2sq_sum, hausdorff, fscore@tau. The NN distances
// are computed once per run (metrics/cache.hpp) and shared by these metrics.
#include <algorithm>
#include <cmath>
#include <numeric>

#include "core/error.hpp"
#include "kernels/common/nn_grid.hpp"
#include "metrics/cache.hpp"
#include "metrics/pooling.hpp"

namespace pcb {
namespace {

double sum(const std::vector<double>& v) { return std::accumulate(v.begin(), v.end(), 0.0); }

std::map<std::string, double> chamfer_l1_avg(const MetricInput& in, const Params&) {
    const auto d = two_way_distances(in, "chamfer_l1_avg");
    const double sp = sum(d->p_to_g), sg = sum(d->g_to_p);
    const double np = static_cast<double>(d->p_to_g.size()),
                 ng = static_cast<double>(d->g_to_p.size());
    add_pool_stats(in, "chamfer_l1_avg", {{"sum_p", sp}, {"n_p", np}, {"sum_g", sg}, {"n_g", ng}});
    return {{"chamfer_l1_avg", 0.5 * (sp / np + sg / ng)}};
}

// x <- (x - mean) / max ||x - mean||, each cloud on its own (PU-GAN / MPU evaluate.py).
std::vector<Vec3f> normalised(const std::vector<Vec3f>& pts) {
    Vec3d c = Vec3d::Zero();
    for (const auto& p : pts) c += p.cast<double>();
    c /= static_cast<double>(pts.size());
    double r = 0;
    for (const auto& p : pts) r = std::max(r, (p.cast<double>() - c).norm());
    if (r == 0) r = 1;
    std::vector<Vec3f> out;
    out.reserve(pts.size());
    for (const auto& p : pts) out.push_back(((p.cast<double>() - c) / r).cast<float>());
    return out;
}

double mean_sq_nn(const std::vector<Vec3f>& from, const std::vector<Vec3f>& to, int threads) {
    double s = 0;  // exact NN distances, as every surface distance (kernels/common/nn_grid.hpp)
    for (double d : NnGrid(to).distances(from, threads)) s += d * d;
    return s / static_cast<double>(from.size());
}

std::map<std::string, double> chamfer_l2sq_sum(const MetricInput& in, const Params&) {
    if (!in.pred || in.pred->empty()) throw Error("chamfer_l2sq_sum: the method output P is empty");
    if (!in.gt || in.gt->empty()) throw Error("chamfer_l2sq_sum: no ground-truth points G");
    require_finite(in.pred->points, "chamfer_l2sq_sum", "the method output P");
    require_finite(in.gt->points, "chamfer_l2sq_sum", "the ground truth G");
    const auto p = normalised(in.pred->points), g = normalised(in.gt->points);
    return {{"chamfer_l2sq_sum", mean_sq_nn(p, g, in.threads) + mean_sq_nn(g, p, in.threads)}};
}

std::map<std::string, double> hausdorff(const MetricInput& in, const Params&) {
    const auto d = two_way_distances(in, "hausdorff");
    return {{"hausdorff", std::max(*std::max_element(d->p_to_g.begin(), d->p_to_g.end()),
                                   *std::max_element(d->g_to_p.begin(), d->g_to_p.end()))}};
}

std::map<std::string, double> fscore(const MetricInput& in, const Params& params) {
    const double tau = params.real("tau");
    const auto d = two_way_distances(in, "fscore");
    auto hits = [tau](const std::vector<double>& v) {
        return static_cast<double>(
            std::count_if(v.begin(), v.end(), [tau](double x) { return x <= tau; }));
    };
    const double hp = hits(d->p_to_g), hg = hits(d->g_to_p);
    const double np = static_cast<double>(d->p_to_g.size()),
                 ng = static_cast<double>(d->g_to_p.size());
    const double precision = hp / np, recall = hg / ng;
    const double f = precision + recall > 0 ? 2 * precision * recall / (precision + recall) : 0.0;
    const std::string at = "@" + json(tau).dump();
    const std::map<std::string, double> stats = {
        {"hits_p", hp}, {"n_p", np}, {"hits_g", hg}, {"n_g", ng}};
    add_pool_stats(in, "fscore" + at, stats);
    add_pool_stats(in, "precision" + at, stats);
    add_pool_stats(in, "recall" + at, stats);
    return {{"fscore" + at, f}, {"precision" + at, precision}, {"recall" + at, recall}};
}

PCB_REGISTER_METRIC(
    "chamfer_l1_avg", chamfer_l1_avg, 1,
    "1/2 [mean_p d(p,G) + mean_g d(g,P)], raw coordinates (default Chamfer distance)", params(),
    output("chamfer_l1_avg", Direction::lower, "cloud units", "symmetric mean NN distance")
        .pooled(pool_two_way_mean));
PCB_REGISTER_METRIC(
    "chamfer_l2sq_sum", chamfer_l2sq_sum, 1,
    "mean_p d(p,G)^2 + mean_g d(g,P)^2, each cloud first normalised on its own to the unit "
    "sphere (PU-GAN, PU-GCN, MPU evaluate.py)",
    params(),
    output("chamfer_l2sq_sum", Direction::lower, "normalised units^2", "squared Chamfer, summed"));
PCB_REGISTER_METRIC("hausdorff", hausdorff, 1,
                    "max(max_p d(p,G), max_g d(g,P)) (not PU-GAN's sum of the two maxima)",
                    params(),
                    output("hausdorff", Direction::lower, "cloud units",
                           "symmetric Hausdorff distance"));
PCB_REGISTER_METRIC(
    "fscore", fscore, 1,
    "F = 2PR/(P+R) with precision P = share of p with d(p,G) <= tau and recall R = share of g "
    "with d(g,P) <= tau; 0 when P+R = 0. Reported as fscore@tau, precision@tau, recall@tau",
    params(param("tau", 0.01, positive(), "distance threshold", "cloud units")),
    output("fscore", Direction::higher, "", "F-score at tau").pooled(pool_fscore),
    output("precision", Direction::higher, "", "share of output points within tau of G")
        .pooled(pool_ratio("hits_p", "n_p")),
    output("recall", Direction::higher, "", "share of ground-truth points within tau of P")
        .pooled(pool_ratio("hits_g", "n_g")));

}  // namespace
}  // namespace pcb
