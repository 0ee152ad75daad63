// Descriptor matching for the RANSAC protocol: exact brute-force 1-NN (docs/metrics.md: "1-NN in
// descriptor space, source -> target, Euclidean"), optional mutual and ratio tests.
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <thread>

#include "core/error.hpp"
#include "kernels/ransac/ransac.hpp"

namespace pcb::ransac {
namespace {

struct Nearest {
    int64_t index = -1;
    float d1_sq = std::numeric_limits<float>::infinity();
    float d2_sq = std::numeric_limits<float>::infinity();
};

using RowMap = Eigen::Map<const Eigen::VectorXf>;

// Two nearest rows of `to` for one query row. Strict < keeps the lower index on ties.
Nearest nearest_two(const float* query, const Features& to) {
    const RowMap q(query, to.dim);
    Nearest best;
    for (size_t j = 0; j < to.size(); ++j) {
        const float d = (RowMap(to.row(j), to.dim) - q).squaredNorm();
        if (d < best.d1_sq) {
            best.d2_sq = best.d1_sq;
            best.d1_sq = d;
            best.index = static_cast<int64_t>(j);
        } else if (d < best.d2_sq) {
            best.d2_sq = d;
        }
    }
    return best;
}

// Every row of `from` against `to`, rows split in contiguous blocks over threads.
std::vector<Nearest> nearest_all(const Features& from, const Features& to, int threads) {
    std::vector<Nearest> out(from.size());
    const size_t n = out.size();
    const size_t workers = std::clamp<size_t>(static_cast<size_t>(std::max(threads, 1)), 1,
                                              std::max<size_t>(n / 64, 1));
    auto run = [&](size_t w) {
        for (size_t i = n * w / workers; i < n * (w + 1) / workers; ++i)
            out[i] = nearest_two(from.row(i), to);
    };
    std::vector<std::thread> pool;
    for (size_t w = 1; w < workers; ++w) pool.emplace_back(run, w);
    run(0);
    for (auto& t : pool) t.join();
    return out;
}

}  // namespace

std::vector<Match> match_features(const Features& source, const Features& target,
                                  const MatchOptions& options, int threads) {
    if (source.dim <= 0 || source.dim != target.dim)
        throw Error("descriptor matching: dims differ or are empty (source " +
                    std::to_string(source.dim) + ", target " + std::to_string(target.dim) + ")");
    std::vector<Match> matches;
    if (source.size() == 0 || target.size() == 0) return matches;
    const std::vector<Nearest> forward = nearest_all(source, target, threads);
    std::vector<Nearest> backward;
    if (options.mutual) backward = nearest_all(target, source, threads);
    const double ratio_sq = options.ratio * options.ratio;
    for (size_t i = 0; i < forward.size(); ++i) {
        const Nearest& f = forward[i];
        if (f.index < 0) continue;  // a non-finite row matches nothing
        if (options.mutual && backward[static_cast<size_t>(f.index)].index != int64_t(i)) continue;
        // d1 < ratio * d2 on distances is d1^2 < ratio^2 * d2^2 (both sides >= 0).
        if (options.ratio > 0.0 && std::isfinite(f.d2_sq) &&
            !(static_cast<double>(f.d1_sq) < ratio_sq * static_cast<double>(f.d2_sq)))
            continue;
        matches.push_back(Match{static_cast<int64_t>(i), f.index});
    }
    return matches;
}

MatchedPairs matched_pairs(const View& source, const View& target, const MatchOptions& options,
                           int threads, const std::string& who) {
    for (const View* v : {&source, &target}) {
        if (!v->features) throw Error(who + ": needs a descriptor stage (no features)");
        if (!v->keypoints) throw Error(who + ": needs a detector stage (no keypoints)");
        if (v->features->size() != v->keypoints->size())
            throw Error(who + ": " + std::to_string(v->features->size()) + " feature rows for " +
                        std::to_string(v->keypoints->size()) + " keypoints");
    }
    MatchedPairs out;
    out.matches = match_features(*source.features, *target.features, options, threads);
    for (const Match& m : out.matches) {
        out.src.push_back(source.keypoints->points[static_cast<size_t>(m.source)]);
        out.dst.push_back(target.keypoints->points[static_cast<size_t>(m.target)]);
    }
    return out;
}

}  // namespace pcb::ransac
