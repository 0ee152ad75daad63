// The parameter schemas of the learned adapters (torchscript_detector and usip,
// torchscript_descriptor and usip_desc); 0 leaves a value to the model's pcbench.json.
#pragma once

#include <string>
#include <vector>

#include "core/params.hpp"

namespace pcb::learned {

/// model, points, nodes, node_subset, normal_radius_m, nms_radius_m, sigma_max.
std::vector<ParamSpec> detector_params(const char* default_model);

/// model, points, normal_radius_m.
std::vector<ParamSpec> descriptor_params(const char* default_model);

/// model, ratio, patch_points, seeds_ratio, batch.
std::vector<ParamSpec> upsampler_params(const char* default_model);

}  // namespace pcb::learned
