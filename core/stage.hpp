// Stage interfaces (DESIGN.md "Stage interfaces"). Randomness comes only from Context::seed.
#pragma once

#include <cstdint>
#include <map>
#include <random>
#include <string>

#include "core/types.hpp"

namespace pcb {

struct Context {
    uint64_t seed = 0;  // derived from the manifest seed and the run id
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

}  // namespace pcb
