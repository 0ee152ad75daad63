// emd metric (docs/metrics.md "EMD"): equal sizes, or an explicit seeded resampling of the larger
// set to the size of the smaller (`resample`: fps or random, recorded in the value name).
#include "metrics/emd.hpp"

#include <algorithm>
#include <numeric>

#include "core/error.hpp"
#include "core/random.hpp"
#include "core/registry.hpp"

namespace pcb {
namespace {

std::vector<Vec3f> random_subset(const std::vector<Vec3f>& pts, size_t k, uint64_t seed) {
    std::mt19937_64 rng(seed);
    const std::vector<size_t> idx = random_subset_indices(pts.size(), k, rng);
    std::vector<Vec3f> out;
    for (size_t i : idx) out.push_back(pts[i]);
    return out;
}

// Farthest point sampling from a seeded random start.
std::vector<Vec3f> fps_subset(const std::vector<Vec3f>& pts, size_t k, uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::vector<double> d(pts.size(), std::numeric_limits<double>::infinity());
    std::vector<Vec3f> out;
    size_t cur = uniform_index(rng, pts.size());
    for (size_t s = 0; s < k; ++s) {
        out.push_back(pts[cur]);
        size_t next = 0;
        double far = -1;
        for (size_t i = 0; i < pts.size(); ++i) {
            d[i] = std::min(d[i], (pts[i] - pts[cur]).cast<double>().squaredNorm());
            if (d[i] > far) far = d[i], next = i;
        }
        cur = next;
    }
    return out;
}

std::map<std::string, double> emd(const MetricInput& in, const Params& params) {
    if (!in.pred || in.pred->empty()) throw Error("emd: the method output P is empty");
    if (!in.gt || in.gt->empty()) throw Error("emd: no ground-truth points G");
    std::vector<Vec3f> p = in.pred->points, g = in.gt->points;
    const std::string resample = params.str("resample");
    std::string suffix;
    if (p.size() != g.size()) {
        if (resample == "none")
            throw Error("emd: |P| = " + std::to_string(p.size()) +
                        " and |G| = " + std::to_string(g.size()) +
                        " differ; set the metric's resample parameter to fps or random");
        const size_t k = std::min(p.size(), g.size());
        auto& big = p.size() > k ? p : g;
        big = resample == "fps" ? fps_subset(big, k, in.seed) : random_subset(big, k, in.seed);
    }
    if (resample != "none") suffix = "@" + resample;
    const EmdResult r = emd_auction(p, g, params.real("gap_rel"));
    return {{"emd" + suffix, r.emd}, {"emd_gap" + suffix, r.gap}};
}

PCB_REGISTER_METRIC(
    "emd", emd, 1,
    "min over bijections of the mean Euclidean distance (auction with epsilon scaling); emd_gap = "
    "certified bound on emd - optimum. Sets of different size need resample (fps|random, seeded)",
    params(param("resample", "none", one_of({"none", "fps", "random"}),
                 "equalise sizes by subsampling the larger set (value names get @fps / @random)"),
           param("gap_rel", 1e-6, positive(), "stop when the gap bound is below gap_rel * emd")),
    output("emd", Direction::lower, "cloud units",
           "earth mover's distance (mean matched distance)"),
    output("emd_gap", Direction::none, "cloud units", "certified bound on emd minus the optimum"));

}  // namespace
}  // namespace pcb
