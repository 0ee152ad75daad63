// Fixed-count keypoint protocol (docs/metrics.md "Keypoint repeatability", fixed-count protocol): a
// detector is asked for exactly k keypoints, the k strongest responses, padded with seeded
// random cloud points when it returns fewer; USIP's random draw offered as an option.
#pragma once

#include <cstddef>
#include <cstdint>

#include "core/types.hpp"

namespace pcb {

struct FixedCount {
    Keypoints keypoints;  // exactly k, selected detections first, then the padding
    size_t padded = 0;    // how many of them are padding (record it with the run)
};

/// Picks exactly `k` keypoints from `detected` (keypoints of `cloud`).
/// - random_order = false (default): the k largest responses, strongest first; ties go to the
///   lower index; NaN responses rank below every number. Needs one response per keypoint.
/// - random_order = true (USIP): k detections drawn uniformly without replacement (seeded),
///   in draw order; responses are not needed (a keypoint without one gets 0).
/// When fewer than k are detected, the rest are distinct cloud points drawn with `seed` whose
/// indices are not a selected keypoint's source_index; they carry source_index = their cloud
/// index and response = 0 (a placeholder, not a detector response; count them by `padded`).
/// A missing source_index vector is read as -1 for every detection.
/// Deterministic: the same inputs and seed give the same picks on every platform.
/// Throws pcb::Error when the cloud has fewer than k points or responses are missing.
FixedCount select_fixed_count(const Keypoints& detected, const Cloud& cloud, size_t k,
                              uint64_t seed, bool random_order = false);

}  // namespace pcb
