// What the harness does around a learned model's call (docs/learned.md "Preprocessing"), every
// random choice drawn in this order from one std::mt19937_64 seeded with Context::seed:
//   1. the finite points of the input (keypoints::finite_part);
//   2. model_points: N of them, a uniform random subset without replacement
//      (random_subset_indices, sorted by input index); a cloud with at most N finite points is
//      given whole, in order (the model then sees fewer than N points: N may vary);
//   3. the per-point features the model's metadata names, from our normals kernel
//      (normals::estimate, viewpoint = the sensor origin (0,0,0)) run on ALL the finite points
//      (the neighbourhoods of the whole cloud, as learned/common/features.py trains on them),
//      then the rows of the model points; an undefined (NaN) normal or curvature gives 0;
//   4. detectors, sample_nodes: M nodes by farthest point sampling (core/fps.hpp: squared
//      Euclidean distance, ties to the lowest index) over a random subset (without replacement,
//      sorted) of round(node_subset * N) model points (at least M, at most N), starting at a
//      uniformly drawn position of that subset;
//   5. the call; 6. detectors, select_keypoints: the sigma threshold and greedy NMS.
// Training code that mirrors these functions sees the inputs the harness gives its model.
#pragma once

#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "core/types.hpp"

namespace pcb::learned {

/// The N points given to a model and their features.
struct ModelPoints {
    std::vector<Vec3f> xyz;       // N points
    std::vector<size_t> source;   // the index of each among the finite points
    std::vector<float> features;  // N x F, row-major, in the order of the feature names
};

/// Points as x, y, z floats one after the other (a model input's layout).
std::vector<float> flat(const std::vector<Vec3f>& points);

/// Step 2 alone: the indices (into `count` points) of the model points: N of them, or all
/// `count` when count <= N.
std::vector<size_t> sample_model_points(size_t count, size_t n, std::mt19937_64& rng);

/// Step 3 alone: the features of every point of `points`, count x F row-major.
std::vector<float> point_features(const std::vector<Vec3f>& points,
                                  const std::vector<std::string>& names, double normal_radius_m,
                                  int threads);

/// Steps 2 and 3 on the finite points `finite` (pcb::Error when empty or n == 0).
ModelPoints model_points(const std::vector<Vec3f>& finite, size_t n,
                         const std::vector<std::string>& feature_names, double normal_radius_m,
                         int threads, std::mt19937_64& rng);

/// Step 4: indices into `xyz` of the M nodes, in FPS pick order. pcb::Error when m > xyz.size().
std::vector<size_t> sample_nodes(const std::vector<Vec3f>& xyz, size_t m, double node_subset,
                                 std::mt19937_64& rng);

/// Step 6: the model's keypoints (M x 3 `kp`, `score`) kept, as indices in ascending order:
/// with sigma_max > 0 (ascending models only) those with score <= sigma_max; then with
/// nms_radius_m > 0 greedy NMS: in order of best score first (smallest for ascending models,
/// largest for descending; ties to the lower index), a keypoint is kept unless a kept one lies
/// within nms_radius_m (distance <= radius).
std::vector<size_t> select_keypoints(const std::vector<float>& kp, const std::vector<float>& score,
                                     bool ascending, double sigma_max, double nms_radius_m);

}  // namespace pcb::learned
