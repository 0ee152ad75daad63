#include "methods/learned/learned_params.hpp"

namespace pcb::learned {
namespace {

ParamSpec model_param(const char* default_model) {
    return names_files(
        param("model", default_model, any(),
              "TorchScript model file (contract pcbench-learned/1): an absolute path, or relative "
              "to $PCB_MODELS_DIR when set, else to the repository's models/ folder; its SHA-256 "
              "enters the run id"),
        ParamContent::model);
}

ParamSpec points_param() {
    return param("points", 0, at_least(0),
                 "N: points given to the model, a seeded random subset of the finite points "
                 "(a cloud with no more is given whole); 0 = the model's preprocess.points",
                 "points");
}

ParamSpec normal_radius_param() {
    return param("normal_radius_m", 0.0, at_least(0.0),
                 "radius of the normals and curvature given as features (our normals kernel, on "
                 "all the finite points); 0 = the model's preprocess.normal_radius_m",
                 "m");
}

}  // namespace

std::vector<ParamSpec> detector_params(const char* default_model) {
    return {model_param(default_model),
            points_param(),
            param("nodes", 0, at_least(0),
                  "M: nodes (FPS over a random subset of the N points, from a seeded random "
                  "start), one keypoint each; 0 = the model's preprocess.nodes",
                  "points"),
            param("node_subset", 0.0, in_range(0.0, 1.0),
                  "fraction of the N points the nodes are picked from (at least M of them); 0 = "
                  "the model's preprocess.node_subset"),
            normal_radius_param(),
            param("nms_radius_m", 0.0, at_least(0.0),
                  "greedy non-maximum suppression: best score first, a keypoint within this "
                  "distance of a kept one is dropped; 0 = off",
                  "m"),
            param("sigma_max", 0.0, at_least(0.0),
                  "drop keypoints whose sigma (score of an ascending model) exceeds this; 0 = off",
                  "m")};
}

std::vector<ParamSpec> descriptor_params(const char* default_model) {
    return {model_param(default_model), points_param(), normal_radius_param()};
}

}  // namespace pcb::learned
