// Helpers shared by the keypoint detectors (methods/keypoints/*.cpp): input checks, the finite
// part of a cloud with its map back to input indices, and assembling Keypoints from indices.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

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

/// Keypoints at input points `indices` (into `input`) with `response`, sorted by index; an
/// index given twice keeps its largest response.
Keypoints keypoints_at(const Cloud& input, const std::vector<int64_t>& indices,
                       const std::vector<float>& response);

/// Throws pcb::Error "<method>: <name> must be > 0 (got v)" unless v > 0 and finite.
void require_positive(const std::string& method, const std::string& name, double v);

}  // namespace pcb::keypoints
