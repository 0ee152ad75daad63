// The metadata a pcbench-learned/1 model carries as the extra file `pcbench.json` of its
// TorchScript archive, and its checks (docs/learned.md "pcbench.json"). LibTorch-free.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace pcb::learned {

inline constexpr const char* kContract = "pcbench-learned/1";

enum class ModelKind { detector, descriptor, upsampler };
const char* to_string(ModelKind kind);

/// The feature names a model may ask for, per point in the order of its `features` list: "nx",
/// "ny", "nz" (the unit normal) and "curv" (the curvature).
const std::vector<std::string>& known_features();

/// pcbench.json's `preprocess` object: what the harness does before the call when the stage's
/// parameters leave it to the model (0). Fields a kind does not use stay 0.
struct Preprocess {
    int64_t points = 0;            // N: points given to the model (> 0)
    int64_t nodes = 0;             // M: FPS nodes (detectors, > 0)
    double node_subset = 0.0;      // fraction of N the nodes are picked from (detectors, (0, 1])
    double normal_radius_m = 0.0;  // radius of the normals, m (> 0 when `features` is not empty)
    double seeds_ratio = 0.0;      // upsamplers: patches per P input points (> 0)
};

/// The checked metadata.
struct ModelMeta {
    ModelKind kind = ModelKind::detector;
    std::string name;                   // the model's own name (free text)
    std::vector<std::string> features;  // per-point features, each one of known_features()
    std::string frame, units;  // "sensor" and "m" for detectors and descriptors; upsamplers:
                               // frame "unit_sphere_patch", units free text
    bool ascending = true;     // detectors: score_order "ascending" (sigma, lower = better)
    int64_t dim = 0;           // descriptors: D (> 0)
    int64_t up_ratio = 0;      // upsamplers: r, output points per patch point (> 0)
    Preprocess preprocess;
};

/// Parses and checks `text` (the content of pcbench.json of model `file`) for a model of kind
/// `expected`. Throws pcb::Error "<file>: pcbench.json/<field> <what is wrong>" (e.g.
/// `m.pt: pcbench.json/kind is "upsampler", expected "detector"`), or "<file>: pcbench.json is
/// not valid JSON (...)".
ModelMeta parse_meta(const std::string& text, const std::string& file, ModelKind expected);

}  // namespace pcb::learned
