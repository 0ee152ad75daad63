#include "methods/keypoints/keypoint_util.hpp"

#include <algorithm>
#include <cmath>
#include <map>

#include "core/error.hpp"

namespace pcb::keypoints {

FinitePart finite_part(const Cloud& input, const std::string& method) {
    if (input.empty()) throw Error(method + ": empty input cloud");
    input.check(method);
    FinitePart part;
    part.cloud.points.reserve(input.size());
    for (size_t i = 0; i < input.size(); ++i) {
        if (!input.points[i].allFinite()) continue;
        part.cloud.points.push_back(input.points[i]);
        if (input.has_normals()) part.cloud.normals.push_back(input.normals[i]);
        part.source.push_back(static_cast<int64_t>(i));
    }
    if (part.cloud.empty()) throw Error(method + ": the cloud has no finite point");
    return part;
}

Keypoints keypoints_at(const Cloud& input, const std::vector<int64_t>& indices,
                       const std::vector<float>& response) {
    std::map<int64_t, float> best;
    for (size_t i = 0; i < indices.size(); ++i) {
        const auto [it, fresh] = best.emplace(indices[i], response[i]);
        if (!fresh) it->second = std::max(it->second, response[i]);
    }
    Keypoints out;
    out.points.reserve(best.size());
    for (const auto& [index, r] : best) {
        out.points.push_back(input.points[static_cast<size_t>(index)]);
        out.source_index.push_back(index);
        out.response.push_back(r);
    }
    return out;
}

void require_positive(const std::string& method, const std::string& name, double v) {
    if (!(v > 0.0) || !std::isfinite(v))
        throw Error(method + ": " + name + " must be > 0 (got " + std::to_string(v) + ")");
}

}  // namespace pcb::keypoints
