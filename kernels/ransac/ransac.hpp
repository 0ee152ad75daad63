// The RANSAC protocol of 3DFeat-Net / USIP (docs/metrics.md "RANSAC as evaluated by 3DFeat-Net /
// USIP"), PCL-free so tests can drive it on exact synthetic correspondences: descriptor matching
// (match_features) and the seeded rigid RANSAC over matched pairs (ransac_rigid). The `ransac`
// aligner (ransac.cpp) chains the two; the peers reuse the matching.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/stage.hpp"
#include "core/types.hpp"

namespace pcb::ransac {

/// One putative correspondence: row `source` of the source features matched to row `target`.
struct Match {
    int64_t source = 0;
    int64_t target = 0;
    bool operator==(const Match& o) const { return source == o.source && target == o.target; }
};

struct MatchOptions {
    bool mutual = false;  // keep i -> j only when j's nearest source row is i
    double ratio = 0.0;   // Lowe's test: keep when d1 < ratio * d2 (Euclidean); 0 = off
};

/// 1-NN of every source row among the target rows (exact Euclidean; ties go to the lower index),
/// then the optional mutual and ratio tests. Sorted by source row. A ratio test with a single
/// target row passes (d2 = infinity); with d1 = d2 = 0 it fails (ambiguous). Rows are split over
/// `threads` threads; each row's answer is computed alone, so the result does not depend on it.
/// Throws pcb::Error when the dims differ or are 0.
std::vector<Match> match_features(const Features& source, const Features& target,
                                  const MatchOptions& options, int threads = 1);

/// Matched keypoint positions of two views: src[i] <-> dst[i] for matches[i].
struct MatchedPairs {
    std::vector<Match> matches;
    std::vector<Vec3f> src, dst;
};

/// match_features on the views' features, with the matched keypoints. Throws pcb::Error
/// "<who>: needs a descriptor stage" / "... a detector stage" when a view lacks them, and when
/// feature rows and keypoints disagree in number.
MatchedPairs matched_pairs(const View& source, const View& target, const MatchOptions& options,
                           int threads, const std::string& who);

struct Options {
    double inlier_threshold_m = 1.0;  // inlier iff ||x_t - T x_s|| < this (KITTI/Oxford: 1 m)
    double confidence = 0.99;         // p of the adaptive stop
    int64_t min_iterations = 10;
    int64_t max_iterations = 10000;
};

struct Result {
    Pose T_target_source = Pose::Identity();  // refit on the best hypothesis' inliers
    int64_t iterations = 0;                   // trials drawn (degenerate samples included)
    int64_t hypothesis_inliers = 0;  // inliers of the best hypothesis (drives the stop rule)
    int64_t inliers = 0;             // inliers recounted under the refit T (reported)
    bool converged = false;          // false: < 3 pairs, or no hypothesis with >= 3 inliers
};

/// Trials the adaptive rule asks for at inlier ratio w: ceil(log(1 - p) / log(1 - w^3)), +inf
/// represented as INT64_MAX when w^3 underflows to 0; 0 when w = 1.
int64_t required_trials(double w, double confidence);

/// Seeded RANSAC over matched pairs (src[i] <-> dst[i]). Each trial draws 3 distinct pairs (a
/// partial Fisher-Yates on one std::mt19937_64(seed)); a sample whose source or target triangle
/// is degenerate (|cross| <= 1e-6 |e1| |e2|, duplicate or collinear points) counts as a trial but
/// makes no hypothesis. Otherwise Umeyama without scale, inliers counted; after each hypothesis
/// with inliers >= the best so far, N = required_trials(inliers / pairs). Stops after
/// max(min_iterations, N) trials, at most max_iterations. Then a least-squares refit on the
/// best hypothesis' inliers and a recount under the refit.
Result ransac_rigid(const std::vector<Vec3f>& src, const std::vector<Vec3f>& dst,
                    const Options& options, uint64_t seed);

/// Pairs with ||dst[i] - T src[i]|| < threshold_m.
int64_t count_inliers(const std::vector<Vec3f>& src, const std::vector<Vec3f>& dst,
                      const Pose& T_target_source, double threshold_m);

/// Least-squares rigid fit (Umeyama without scale, double) of the pairs listed in `indices`.
Pose fit_rigid(const std::vector<Vec3f>& src, const std::vector<Vec3f>& dst,
               const std::vector<int64_t>& indices);

}  // namespace pcb::ransac
