// Deviation from the ground-truth surface (docs/metrics.md "deviation_mean, deviation_std"; AR-GCN,
// PU-GAN "P2F") and normal error ("Normal error").
#include <algorithm>
#include <cmath>

#include "core/error.hpp"
#include "core/knn.hpp"
#include "metrics/cache.hpp"
#include "metrics/pooling.hpp"

namespace pcb {
namespace {

std::map<std::string, double> summary(const MetricInput& in, const std::string& prefix,
                                      const std::vector<double>& d) {
    const auto stats = moment_stats(d);
    const double mean = stats.at("sum") / stats.at("n");
    add_pool_stats(in, prefix + "_mean", stats);
    add_pool_stats(in, prefix + "_std", stats);
    return {{prefix + "_mean", mean},
            {prefix + "_std", population_std(d)},
            {prefix + "_max", *std::max_element(d.begin(), d.end())}};
}

std::map<std::string, double> deviation(const MetricInput& in, const Params&) {
    if (!in.mesh) return summary(in, "deviation_pts", two_way_distances(in, "deviation")->p_to_g);
    const auto on_mesh = pred_on_mesh(in, "deviation");
    std::vector<double> d;
    d.reserve(on_mesh->size());
    for (const auto& s : *on_mesh) d.push_back(s.dist);
    return summary(in, "deviation", d);
}

double angle_deg(const Vec3d& a, const Vec3d& b, size_t i) {
    if (a.norm() == 0)
        throw Error("normal_err: output point " + std::to_string(i) + " has a zero normal");
    if (b.norm() == 0)
        throw Error("normal_err: the true normal at output point " + std::to_string(i) +
                    " is undefined (its closest face has no area)");
    const double c = std::fabs(a.dot(b)) / (a.norm() * b.norm());
    return std::acos(std::min(1.0, c)) * 180.0 / M_PI;  // unsigned: min(theta, 180 - theta)
}

std::map<std::string, double> normal_error(const MetricInput& in, const Params&) {
    if (!in.pred || in.pred->empty()) throw Error("normal_err: the method output P is empty");
    if (!in.pred->has_normals()) throw Error("normal_err: the method output has no normals");
    std::vector<double> err;
    err.reserve(in.pred->size());
    if (in.mesh) {
        const auto bvh = mesh_bvh(in, "normal_err");
        const auto on_mesh = pred_on_mesh(in, "normal_err");
        for (size_t i = 0; i < on_mesh->size(); ++i)
            err.push_back(angle_deg(in.pred->normals[i].cast<double>(),
                                    bvh->triangle_normal((*on_mesh)[i].triangle), i));
    } else {
        if (!in.gt || in.gt->empty() || !in.gt->has_normals())
            throw Error("normal_err: needs a mesh or ground-truth points with normals");
        const KdTree tree(in.gt->points);
        for (size_t i = 0; i < in.pred->size(); ++i)
            err.push_back(angle_deg(in.pred->normals[i].cast<double>(),
                                    in.gt->normals[tree.nearest(in.pred->points[i])].cast<double>(),
                                    i));
    }
    const auto stats = moment_stats(err);
    add_pool_stats(in, "normal_err_mean_deg", stats);
    add_pool_stats(in, "normal_err_rms_deg", stats);
    std::vector<double> sorted = err;
    std::sort(sorted.begin(), sorted.end());
    const size_t m = sorted.size() / 2;
    const double median = sorted.size() % 2 ? sorted[m] : 0.5 * (sorted[m - 1] + sorted[m]);
    const double n = stats.at("n");
    return {{"normal_err_mean_deg", stats.at("sum") / n},
            {"normal_err_median_deg", median},
            {"normal_err_rms_deg", std::sqrt(stats.at("sumsq") / n)}};
}

double pool_rms(const std::vector<std::map<std::string, double>>& runs) {
    double n = 0, sumsq = 0;
    for (const auto& r : runs) {
        auto in = r.find("n"), sq = r.find("sumsq");
        if (in != r.end() && sq != r.end()) n += in->second, sumsq += sq->second;
    }
    return n > 0 ? std::sqrt(sumsq / n) : std::nan("");
}

PCB_REGISTER_METRIC(
    "deviation", deviation, 1,
    "per output point the exact distance to the ground-truth mesh surface (point-to-triangle, "
    "BVH); mean, population std, max. Without a mesh: d(p,G), reported as deviation_pts_*",
    params(),
    output("deviation_mean", Direction::lower, "cloud units", "mean point-to-surface distance")
        .pooled(pool_mean),
    output("deviation_std", Direction::lower, "cloud units", "population std of it")
        .pooled(pool_std),
    output("deviation_max", Direction::lower, "cloud units", "largest point-to-surface distance"),
    output("deviation_pts_mean", Direction::lower, "cloud units", "mean d(p,G) (no mesh)")
        .pooled(pool_mean),
    output("deviation_pts_std", Direction::lower, "cloud units", "population std of d(p,G)")
        .pooled(pool_std),
    output("deviation_pts_max", Direction::lower, "cloud units", "max d(p,G)"));
PCB_REGISTER_METRIC(
    "normal_err", normal_error, 1,
    "unsigned angle between each output normal and the true surface normal at its closest "
    "surface point (mesh), or at its nearest ground-truth point (points with normals)",
    params(),
    output("normal_err_mean_deg", Direction::lower, "deg", "mean angle").pooled(pool_mean),
    output("normal_err_median_deg", Direction::lower, "deg", "median angle"),
    output("normal_err_rms_deg", Direction::lower, "deg", "RMS angle").pooled(pool_rms));

}  // namespace
}  // namespace pcb
