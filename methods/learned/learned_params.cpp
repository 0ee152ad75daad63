#include "methods/learned/learned_params.hpp"

#include "methods/upsamplers/upsample_util.hpp"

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

std::vector<ParamSpec> upsampler_params(const char* default_model) {
    return {model_param(default_model), ratio_param(),
            param("patch_points", 0, at_least(0),
                  "P: points per patch, the P nearest points of each seed (a cloud with fewer "
                  "is one patch, its points repeated in order up to P); 0 = the model's "
                  "preprocess.points",
                  "points"),
            param("seeds_ratio", 0.0, at_least(0.0),
                  "patches per P points: floor(N / P x seeds_ratio) FPS seeds (at least 1) for a "
                  "cloud of N points (PU-GAN's patch_num_ratio); 0 = the model's "
                  "preprocess.seeds_ratio"),
            param("batch", 16, in_range(1, 4096),
                  "patches per model call (the same batch gives the same bits; it enters the run "
                  "id)",
                  "patches")};
}

}  // namespace pcb::learned
