// The parameters of the SHOT descriptors, ours (shot.cpp) and PCL's (shot_pcl.cpp): one schema,
// so a manifest switches between them by the method name alone. PCL-free.
#pragma once

#include <vector>

#include "core/params.hpp"
#include "methods/descriptors/describe_util.hpp"

namespace pcb {

inline std::vector<ParamSpec> shot_params() {
    return {param("radius_m", 0.25, positive(), "support radius of the descriptor", "m"),
            param("lrf_radius_m", 0.0, at_least(0.0),
                  "radius of the SHOT local reference frame; 0: radius_m", "m"),
            normal_radius_param()};
}

}  // namespace pcb
