#include "methods/learned/learned_input.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "core/error.hpp"
#include "core/fps.hpp"
#include "core/random.hpp"
#include "kernels/normals/normals_kernel.hpp"

namespace pcb::learned {

std::vector<float> flat(const std::vector<Vec3f>& points) {
    std::vector<float> out;
    out.reserve(points.size() * 3);
    for (const auto& p : points) out.insert(out.end(), {p.x(), p.y(), p.z()});
    return out;
}

std::vector<size_t> sample_model_points(size_t count, size_t n, std::mt19937_64& rng) {
    if (count > n) return random_subset_indices(count, n, rng);
    std::vector<size_t> idx(count);
    std::iota(idx.begin(), idx.end(), size_t{0});
    return idx;
}

std::vector<float> point_features(const std::vector<Vec3f>& points,
                                  const std::vector<std::string>& names, double normal_radius_m,
                                  int threads) {
    const size_t f = names.size();
    std::vector<float> out(points.size() * f, 0.f);
    if (f == 0) return out;
    const normals::Result r = normals::estimate(points, normal_radius_m, Vec3f::Zero(), threads);
    auto value = [&](size_t i, const std::string& name) {
        const float v = name == "curv" ? r.curvature[i]
                                       : r.normals[i][name == "nx" ? 0 : (name == "ny" ? 1 : 2)];
        return std::isfinite(v) ? v : 0.f;
    };
    for (size_t i = 0; i < points.size(); ++i)
        for (size_t j = 0; j < f; ++j) out[i * f + j] = value(i, names[j]);
    return out;
}

ModelPoints model_points(const std::vector<Vec3f>& finite, size_t n,
                         const std::vector<std::string>& feature_names, double normal_radius_m,
                         int threads, std::mt19937_64& rng) {
    if (finite.empty()) throw Error("no finite point to give the model");
    if (n == 0) throw Error("the model's point count N is 0");
    ModelPoints m;
    m.source = sample_model_points(finite.size(), n, rng);
    m.xyz.reserve(m.source.size());
    for (const size_t i : m.source) m.xyz.push_back(finite[i]);
    // Features of the whole cloud (as the models were trained), then the rows of the subset.
    const std::vector<float> all = point_features(finite, feature_names, normal_radius_m, threads);
    const size_t f = feature_names.size();
    m.features.reserve(m.source.size() * f);
    for (const size_t i : m.source)
        m.features.insert(m.features.end(), all.begin() + static_cast<std::ptrdiff_t>(i * f),
                          all.begin() + static_cast<std::ptrdiff_t>((i + 1) * f));
    return m;
}

std::vector<size_t> sample_nodes(const std::vector<Vec3f>& xyz, size_t m, double node_subset,
                                 std::mt19937_64& rng) {
    if (m > xyz.size())
        throw Error(std::to_string(m) + " nodes asked from " + std::to_string(xyz.size()) +
                    " model points");
    const auto wanted = static_cast<size_t>(std::llround(node_subset * double(xyz.size())));
    const size_t size = std::min(std::max(wanted, m), xyz.size());
    const std::vector<size_t> subset = random_subset_indices(xyz.size(), size, rng);
    std::vector<Vec3f> pts;
    pts.reserve(size);
    for (const size_t i : subset) pts.push_back(xyz[i]);
    const size_t start = size == 0 ? 0 : static_cast<size_t>(uniform_index(rng, size));
    std::vector<size_t> picks = farthest_point_sample(pts, m, start);
    for (size_t& p : picks) p = subset[p];
    return picks;
}

std::vector<size_t> select_keypoints(const std::vector<float>& kp, const std::vector<float>& score,
                                     bool ascending, double sigma_max, double nms_radius_m) {
    std::vector<size_t> order;
    for (size_t i = 0; i < score.size(); ++i)
        if (!(sigma_max > 0.0 && ascending && score[i] > sigma_max)) order.push_back(i);
    if (!(nms_radius_m > 0.0)) return order;
    std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
        return ascending ? score[a] < score[b] : score[a] > score[b];
    });
    const double r2 = nms_radius_m * nms_radius_m;
    std::vector<size_t> kept;
    for (const size_t i : order) {
        bool clear = true;
        for (const size_t k : kept) {
            double d2 = 0.0;
            for (int c = 0; c < 3; ++c) {
                const double d = double(kp[i * 3 + c]) - double(kp[k * 3 + c]);
                d2 += d * d;
            }
            if (d2 <= r2) {
                clear = false;
                break;
            }
        }
        if (clear) kept.push_back(i);
    }
    std::sort(kept.begin(), kept.end());
    return kept;
}

}  // namespace pcb::learned
