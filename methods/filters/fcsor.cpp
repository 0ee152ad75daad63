// fcsor: fast cluster statistical outlier removal, Algorithm 1 ("Pretreatment", its FCSOR
// function) of Zhao et al. (papers/001, docs/papers.md), after Balta et al. (2018): a grid of
// clusters over the bounding box; SOR statistics only over the clusters holding fewer points than
// the average; points elsewhere kept as they are. Our reading where the pseudo-code is ambiguous:
//  - Steps 3-7, "ClusterLength = max{x} - min{x}/N" (parentheses lost): each axis of the finite
//    points' bounding box is cut into N = `clusters` equal parts, N^3 clusters (cells); a point
//    on the max face goes to the last cell.
//  - Step 12, "mu_u = i/N": the average points per cluster over the occupied clusters (empty
//    cells hold no points; i/N with N per axis would mark every cluster sparse).
//  - Step 8: d_i is SOR's mean distance to the k nearest neighbours in the whole cloud, the point
//    excluded (computed as `sor` does); the prose's "average squared Euclidean distance"
//    contradicts the pseudo-code and is not followed. As in Balta et al., d_i is computed only
//    for the points of sparse clusters: that is the speed-up.
//  - Steps 13-17: clusters with fewer points than mu_u (strict); d-bar and sigma over the d_i of
//    all their points together (one statistic, not one per cluster); sigma the population std
//    (the paper's sqrt(1/n sum d_i) is a typo for sqrt(1/n sum (d_i - d-bar)^2)); a point of a
//    sparse cluster kept iff d-bar - mu*sigma <= d_i <= d-bar + mu*sigma (band = two_sided, the
//    paper's P'), or iff d_i <= d-bar + mu*sigma (band = upper, SOR's one-sided cut).
//  - mu (the paper's denoising coefficient) is `std_mul`; defaults are the paper's N = 10,
//    k = 50, mu = 1. Points with a non-finite coordinate are kept unclustered, as in `sor`.
// Counts: clusters (occupied), clusters_checked, points_checked.
#include <algorithm>
#include <cmath>
#include <limits>

#include "core/registry.hpp"
#include "kernels/sor/sor_kernel.hpp"

namespace pcb {
namespace {

// Cluster (cell) of each point on an n^3 grid over the finite points' box; -1 when non-finite.
std::vector<int64_t> cluster_of(const std::vector<Vec3f>& pts, int64_t n) {
    Eigen::AlignedBox3d box;
    for (const auto& p : pts)
        if (p.allFinite()) box.extend(p.cast<double>());
    const Vec3d length = box.sizes() / static_cast<double>(n);
    std::vector<int64_t> cell(pts.size(), -1);
    for (size_t i = 0; i < pts.size(); ++i) {
        if (!pts[i].allFinite()) continue;
        int64_t c[3];
        for (int a = 0; a < 3; ++a) {
            const double t = length[a] > 0 ? (pts[i][a] - box.min()[a]) / length[a] : 0.0;
            c[a] = std::min(static_cast<int64_t>(t), n - 1);
        }
        cell[i] = c[0] + n * (c[1] + n * c[2]);
    }
    return cell;
}

struct Band {
    double lo = -std::numeric_limits<double>::infinity(), hi = 0;
    bool contains(float d) const { return d >= lo && d <= hi; }
};

// Step 15-17: mean and population std of d over the checked points, in input order.
Band band_of(const std::vector<float>& d, const std::vector<uint8_t>& checked, double mu,
             bool two_sided) {
    double sum = 0, n = 0, sq = 0;
    for (size_t i = 0; i < d.size(); ++i)
        if (checked[i]) sum += d[i], n += 1;
    const double mean = n > 0 ? sum / n : 0.0;
    for (size_t i = 0; i < d.size(); ++i)
        if (checked[i]) sq += (d[i] - mean) * (d[i] - mean);
    const double sigma = n > 0 ? std::sqrt(sq / n) : 0.0;
    Band band;
    band.hi = mean + mu * sigma;
    if (two_sided) band.lo = mean - mu * sigma;
    return band;
}

struct Fcsor final : CloudStage {
    int64_t clusters, k;
    double std_mul;
    bool two_sided;
    explicit Fcsor(const Params& p)
        : clusters(p.integer("clusters")),
          k(p.integer("k")),
          std_mul(p.real("std_mul")),
          two_sided(p.str("band") == "two_sided") {}

    Cloud apply(const Cloud& input, Context& ctx) const override {
        sor::check_input("fcsor", input, k);
        const std::vector<int64_t> cell = cluster_of(input.points, clusters);
        std::vector<uint32_t> count(static_cast<size_t>(clusters * clusters * clusters), 0);
        for (const int64_t c : cell)
            if (c >= 0) ++count[static_cast<size_t>(c)];
        const auto occupied =
            std::count_if(count.begin(), count.end(), [](uint32_t c) { return c > 0; });
        const double average = static_cast<double>(sor::count_finite(input.points)) /
                               static_cast<double>(occupied);  // step 12
        std::vector<uint8_t> checked(input.size(), 0);         // step 13: sparse clusters
        for (size_t i = 0; i < input.size(); ++i)
            checked[i] = cell[i] >= 0 && count[static_cast<size_t>(cell[i])] < average;
        const auto points_checked = std::count(checked.begin(), checked.end(), 1);
        const std::vector<float> d =  // only for checked points: FCSOR's speed-up
            points_checked == 0
                ? std::vector<float>(input.size(), 0.f)
                : sor::mean_knn_distances(input.points, static_cast<int>(k), ctx.threads, &checked);
        const Band band = band_of(d, checked, std_mul, two_sided);
        Cloud out = input.empty_like(input.size());
        for (size_t i = 0; i < input.size(); ++i)
            if (!checked[i] || band.contains(d[i])) out.push_from(input, i);
        ctx.counts["clusters"] = static_cast<double>(occupied);
        ctx.counts["clusters_checked"] = static_cast<double>(std::count_if(
            count.begin(), count.end(), [&](uint32_t c) { return c > 0 && c < average; }));
        ctx.counts["points_checked"] = static_cast<double>(points_checked);
        return out;
    }
};

PCB_REGISTER_FILTER("fcsor", Fcsor, 1,
                    "fast cluster SOR (Zhao et al. Algorithm 1, after Balta et al. 2018): SOR "
                    "band only over grid clusters with fewer points than the average",
                    param("clusters", 10, in_range(1, 128),
                          "clusters per axis of the bounding box (the paper's N; N^3 cells)"),
                    param("k", 50, at_least(1),
                          "neighbours averaged per point, the point itself excluded", "points"),
                    param("std_mul", 1.0, at_least(0.0),
                          "band half-width in population standard deviations (the paper's mu)"),
                    param("band", "two_sided", one_of({"two_sided", "upper"}),
                          "two_sided: keep d-bar - mu*sigma <= d <= d-bar + mu*sigma (the "
                          "paper); upper: keep d <= d-bar + mu*sigma (SOR's cut)"));

}  // namespace
}  // namespace pcb
