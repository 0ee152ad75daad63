// Helpers shared by the keypoint detectors (methods/detectors/*.cpp): input checks, the finite
// part of a cloud with its map back to input indices, and assembling Keypoints from indices.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/params.hpp"
#include "core/types.hpp"

namespace pcb::keypoints {

/// The finite points of a cloud (with their normals when the cloud has them) and, for each,
/// its index in the input. Detectors run on `cloud` and report `source[i]`.
struct FinitePart {
    Cloud cloud;
    std::vector<int64_t> source;
};

/// Throws pcb::Error "<method>: empty input cloud" or "<method>: the cloud has no finite point".
FinitePart finite_part(const Cloud& input, const std::string& method);

/// The parameters of `iss` and its peer `iss_open3d` (their schemas differ only in whether a
/// radius may be 0, Open3D's "from the model resolution").
struct IssParams {
    double salient_radius_m, non_max_radius_m, gamma_21, gamma_32;
    int64_t min_neighbors;
    explicit IssParams(const Params& p);
};

/// The parameters harris3d (ours) and harris3d_pcl (PCL's) share, in schema order: response
/// (harris, noble, lowe, tomasi, curvature), radius_m, normal_radius_m, threshold,
/// non_max_suppression.
std::vector<ParamSpec> harris_params();

/// Keypoints at input points `indices` (into `input`) with `response`, sorted by index; an
/// index given twice keeps its largest response.
Keypoints keypoints_at(const Cloud& input, const std::vector<int64_t>& indices,
                       const std::vector<float>& response);

}  // namespace pcb::keypoints
