// Fixed-count protocol (docs/metrics.md "Keypoint repeatability"); see keypoint_select.hpp.
#include "metrics/keypoint_select.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <string>
#include <unordered_set>
#include <vector>

#include "core/error.hpp"
#include "core/random.hpp"

namespace pcb {
namespace {

// Indices of the k strongest detections: response descending, NaN last, ties by lower index.
std::vector<size_t> strongest(const Keypoints& detected, size_t k) {
    std::vector<size_t> order(detected.size());
    std::iota(order.begin(), order.end(), size_t{0});
    const auto& r = detected.response;
    auto stronger = [&r](size_t i, size_t j) {
        const bool nan_i = std::isnan(r[i]), nan_j = std::isnan(r[j]);
        if (nan_i != nan_j) return nan_j;
        if (!nan_i && r[i] != r[j]) return r[i] > r[j];
        return i < j;
    };
    const size_t m = std::min(k, order.size());
    std::partial_sort(order.begin(), order.begin() + static_cast<std::ptrdiff_t>(m), order.end(),
                      stronger);
    order.resize(m);
    return order;
}

// The first m entries of a seeded Fisher-Yates shuffle of `pool` (uniform without replacement).
template <class T>
std::vector<T> draw(std::vector<T> pool, size_t m, std::mt19937_64& rng) {
    for (size_t i = 0; i < m; ++i) {
        const size_t j = i + static_cast<size_t>(uniform_index(rng, pool.size() - i));
        std::swap(pool[i], pool[j]);
    }
    pool.resize(m);
    return pool;
}

int64_t source_of(const Keypoints& kp, size_t i) {
    return kp.source_index.empty() ? -1 : kp.source_index[i];
}

}  // namespace

FixedCount select_fixed_count(const Keypoints& detected, const Cloud& cloud, size_t k,
                              uint64_t seed, bool random_order) {
    const size_t finite = static_cast<size_t>(std::count_if(
        cloud.points.begin(), cloud.points.end(), [](const Vec3f& p) { return p.allFinite(); }));
    if (finite < k)
        throw Error("fixed-count keypoints: asked for " + std::to_string(k) +
                    " keypoints but the cloud has only " + std::to_string(finite) +
                    " finite points to pad from");
    if (!detected.source_index.empty() && detected.source_index.size() != detected.size())
        throw Error("fixed-count keypoints: source_index has " +
                    std::to_string(detected.source_index.size()) + " entries for " +
                    std::to_string(detected.size()) + " keypoints");
    if (!random_order && detected.response.size() != detected.size())
        throw Error("fixed-count keypoints: " + std::to_string(detected.response.size()) +
                    " responses for " + std::to_string(detected.size()) +
                    " keypoints; selection by response needs one each (or use random order)");
    std::mt19937_64 rng(seed);
    std::vector<size_t> picks;
    if (random_order) {
        std::vector<size_t> all(detected.size());
        std::iota(all.begin(), all.end(), size_t{0});
        picks = draw(std::move(all), std::min(k, detected.size()), rng);
    } else {
        picks = strongest(detected, k);
    }

    FixedCount out;
    Keypoints& kp = out.keypoints;
    std::unordered_set<int64_t> taken;
    for (size_t i : picks) {
        kp.points.push_back(detected.points[i]);
        kp.source_index.push_back(source_of(detected, i));
        kp.response.push_back(detected.response.empty() ? 0.f : detected.response[i]);
        if (kp.source_index.back() >= 0) taken.insert(kp.source_index.back());
    }
    // Padding: finite cloud points not already selected, in index order, then a seeded draw.
    // Enough remain: at most picks.size() indices are taken and the finite points are >= k.
    out.padded = k - picks.size();
    if (out.padded == 0) return out;
    std::vector<int64_t> free_idx;
    free_idx.reserve(cloud.size());
    for (size_t i = 0; i < cloud.size(); ++i)
        if (cloud.points[i].allFinite() && !taken.count(static_cast<int64_t>(i)))
            free_idx.push_back(static_cast<int64_t>(i));
    for (int64_t i : draw(std::move(free_idx), out.padded, rng)) {
        kp.points.push_back(cloud.points[static_cast<size_t>(i)]);
        kp.source_index.push_back(i);
        kp.response.push_back(0.f);
    }
    return out;
}

}  // namespace pcb
