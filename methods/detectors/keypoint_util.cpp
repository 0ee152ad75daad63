#include "methods/detectors/keypoint_util.hpp"

#include <algorithm>
#include <cmath>
#include <map>

#include "core/error.hpp"

namespace pcb::keypoints {

FinitePart finite_part(const Cloud& input, const std::string& method) {
    if (input.empty()) throw Error(method + ": empty input cloud");
    input.check(method);
    FinitePart part;
    std::vector<size_t> index;
    part.cloud = finite_points(input, &index);
    part.cloud.colors.clear();  // detectors see positions and normals
    part.cloud.intensity.clear();
    part.source.assign(index.begin(), index.end());
    if (part.cloud.empty()) throw Error(method + ": the cloud has no finite point");
    return part;
}

IssParams::IssParams(const Params& p)
    : salient_radius_m(p.real("salient_radius_m")),
      non_max_radius_m(p.real("non_max_radius_m")),
      gamma_21(p.real("gamma_21")),
      gamma_32(p.real("gamma_32")),
      min_neighbors(p.integer("min_neighbors")) {}

std::vector<ParamSpec> harris_params() {
    return {
        param("response", "harris", one_of({"harris", "noble", "lowe", "tomasi", "curvature"}),
              "response function (PCL's HARRIS, NOBLE, LOWE, TOMASI, CURVATURE)"),
        param("radius_m", 0.1, positive(),
              "neighbourhood of the normal covariance and of the non-maximum suppression", "m"),
        param("normal_radius_m", 0.1, positive(),
              "radius of the normal (and curvature) estimation when the cloud has no normals", "m"),
        param("threshold", 1e-4, any(),
              "responses below this are dropped (planes and ridges score ~0)"),
        param("non_max_suppression", true,
              "keep only local maxima of the response within radius_m")};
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

}  // namespace pcb::keypoints
