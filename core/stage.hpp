// Stage interfaces (docs/design.md "Stage interfaces"). Randomness comes only from Context::seed.
#pragma once

#include <cstdint>
#include <map>
#include <random>
#include <string>

#include "core/types.hpp"

namespace pcb {

struct Context {
    uint64_t seed = 0;  // from the view's data seed and the stages up to this one (pipeline.cpp)
    int threads = 1;    // threads a stage may use; results must not depend on it
    /// What a stage wants in its run's record besides the point count ("signals", "edges",
    /// "clusters"): the runner stores each as counts."<name>.<stage>". Must not depend on threads.
    std::map<std::string, double> counts = {};
    std::mt19937_64 rng() const { return std::mt19937_64(seed); }
};

/// Cloud -> cloud stages: filters (GNG, voxel grid, SOR, samplers, ...) and upsamplers.
struct CloudStage {
    virtual ~CloudStage() = default;
    virtual Cloud apply(const Cloud& input, Context& ctx) const = 0;
};
using Filter = CloudStage;
using Upsampler = CloudStage;

/// Keypoint detectors: every detection with its response (larger = stronger) and, when it is an
/// input point, its source index. The harness applies the fixed-count protocol (the detector's
/// `keypoints` and `keypoint_order` parameters) afterwards, so adapters return all they find.
/// A detector whose detections do not depend on Context::seed declares
/// `static constexpr bool kSeedFree = true;` in its class (MethodInfo::seed_free): the harness then
/// detects once per view for every fixed-count setting of a sweep (`keypoints` 4 ... 512 share one
/// call). A test runs every such detector under two seeds and asks for the same output.
struct Detector {
    virtual ~Detector() = default;
    virtual Keypoints detect(const Cloud& cloud, Context& ctx) const = 0;
};

/// Descriptors: exactly one row per keypoint, in keypoint order. A keypoint whose descriptor is
/// undefined (no neighbours, no normal) gets a row of NaN: the harness drops such keypoints
/// before matching and counts them (counts "keypoints_dropped").
struct Descriptor {
    virtual ~Descriptor() = default;
    virtual Features describe(const Cloud& cloud, const Keypoints& keypoints,
                              Context& ctx) const = 0;
};

/// What an aligner sees of one view: the cloud after the cloud stages, and, when the run has
/// detector and descriptor stages, its keypoints and their features (rows match keypoints).
struct View {
    const Cloud* cloud = nullptr;
    const Keypoints* keypoints = nullptr;  // null without a detector stage
    const Features* features = nullptr;    // null without a descriptor stage
};

/// An aligner's answer. T_target_source maps the source view into the target's frame.
struct Alignment {
    Pose T_target_source = Pose::Identity();
    int64_t ransac_iterations = 0;  // hypotheses actually tried (0 for non-RANSAC aligners)
    int64_t inliers = 0;            // correspondences within the inlier threshold at the end
    int64_t correspondences = 0;    // putative correspondences the aligner started from
    bool converged = true;          // false: the aligner found no transform (T is its guess)
};

/// Registration: source (view B) into target (view A). `initial` is the previous aligner's
/// answer in a chain (identity for the first): refiners such as ICP start from it.
struct Aligner {
    virtual ~Aligner() = default;
    virtual Alignment align(const View& source, const View& target, const Pose& initial,
                            Context& ctx) const = 0;
};

}  // namespace pcb
