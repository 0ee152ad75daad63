// ransac: ours, the 3DFeat-Net / USIP protocol of docs/metrics.md. Putative matches are the 1-NN of
// every source feature among the target features (optional mutual and ratio tests); a seeded
// 3-point RANSAC with an SVD fit and the adaptive stop at confidence p; a least-squares refit on
// the best hypothesis' inliers. Reported: trials run (degenerate samples included), inliers
// recounted under the returned (refit) T, and the number of putative matches. `initial` is
// ignored except as the answer when RANSAC finds nothing (converged = false: fewer than 3 matches
// or no hypothesis with 3 inliers). Deterministic by ctx.seed; ctx.threads only splits the
// matching rows, which does not change the matches.
#include "kernels/ransac/ransac.hpp"

#include <string>

#include "core/error.hpp"
#include "core/registry.hpp"

namespace pcb {
namespace {

struct Ransac final : Aligner {
    ransac::Options options;
    ransac::MatchOptions match;
    explicit Ransac(const Params& p) {
        options.inlier_threshold_m = p.real("inlier_threshold_m");
        options.confidence = p.real("confidence");
        options.min_iterations = p.integer("min_iterations");
        options.max_iterations = p.integer("max_iterations");
        match.mutual = p.boolean("mutual");
        match.ratio = p.real("ratio");
        if (options.min_iterations > options.max_iterations)
            throw Error("ransac: min_iterations exceeds max_iterations");
    }

    Alignment align(const View& source, const View& target, const Pose& initial,
                    Context& ctx) const override {
        const auto pairs = ransac::matched_pairs(source, target, match, ctx.threads, "ransac");
        const auto r = ransac::ransac_rigid(pairs.src, pairs.dst, options, ctx.seed);
        Alignment a;
        a.T_target_source = r.converged ? r.T_target_source : initial;
        a.ransac_iterations = r.iterations;
        a.inliers = r.inliers;
        a.correspondences = static_cast<int64_t>(pairs.matches.size());
        a.converged = r.converged;
        return a;
    }
};

// The defaults are the library's (kernels/ransac/ransac.hpp), written once there.
const ransac::Options kOptions;
const ransac::MatchOptions kMatch;

PCB_REGISTER_ALIGNER(
    "ransac", Ransac, 1,
    "3DFeat-Net/USIP RANSAC: 1-NN feature matches, 3-point samples, SVD fit, adaptive stop, "
    "refit on inliers",
    param("inlier_threshold_m", kOptions.inlier_threshold_m, positive(),
          "inlier iff ||x_t - T x_s|| < this; 1.0 m is the protocol's value for KITTI/Oxford, "
          "set it to the dataset's scale",
          "m"),
    param("confidence", kOptions.confidence, in_open_closed(0.0, 1.0),
          "p of the adaptive stop N = log(1 - p) / log(1 - w^3); 1 = run max_iterations "
          "unless every match is an inlier"),
    param("min_iterations", static_cast<int>(kOptions.min_iterations), at_least(1),
          "trials run at least", "trials"),
    param("max_iterations", static_cast<int>(kOptions.max_iterations), at_least(1),
          "trials run at most", "trials"),
    param("mutual", kMatch.mutual, "keep a match only when it is also the target's 1-NN"),
    param("ratio", kMatch.ratio, in_range(0.0, 1.0),
          "Lowe's ratio test: keep when d1 < ratio * d2 (Euclidean); 0 = off"));

}  // namespace
}  // namespace pcb
