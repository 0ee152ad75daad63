// Registry of methods, metrics and dataset generators, filled by static registrars in each
// adapter's .cpp (the pattern of small_gicp's engines). Look-ups by name; listings sorted.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <type_traits>
#include <vector>

#include "core/params.hpp"
#include "core/stage.hpp"

namespace pcb {

enum class StageKind { filter, upsampler, detector, descriptor, aligner };
const char* to_string(StageKind k);

struct MethodInfo {
    std::string name;
    StageKind kind = StageKind::filter;
    int version = 1;  // bump when the output for the same params changes; part of the run id
    std::string doc;
    std::vector<ParamSpec> params;
    // Exactly one factory is set, matching `kind` (filters and upsamplers: make_cloud_stage).
    std::function<std::unique_ptr<CloudStage>(const Params&)> make_cloud_stage = {};
    std::function<std::unique_ptr<Detector>(const Params&)> make_detector = {};
    std::function<std::unique_ptr<Descriptor>(const Params&)> make_descriptor = {};
    std::function<std::unique_ptr<Aligner>(const Params&)> make_aligner = {};
};

/// Parameters every detector has besides its own (appended at registration): the fixed-count
/// protocol of docs/metrics.md applied by the harness to the detector's output.
std::vector<ParamSpec> fixed_count_params();

enum class Direction { lower, higher, none };
const char* to_string(Direction d);

/// Combines the sufficient statistics of several runs into one pooled value.
using PoolFn = std::function<double(const std::vector<std::map<std::string, double>>&)>;

/// One value a metric reports. Names may carry a parameter suffix after '@' ("fscore@0.01").
struct MetricOutput {
    std::string name;
    Direction direction = Direction::lower;
    std::string unit;
    std::string doc;
    bool timing = false;     // wall-clock derived: varies between runs, excluded from determinism
    bool per_stage = false;  // also reported as "<name>.<stage>" for each stage
    PoolFn pool = {};        // set when the value has a pooled form (all points of all runs)
};

struct MetricCache;  // metrics/cache.hpp: work shared by the metrics of one run

/// What a metric sees of a finished run. Pointers are null when the run has no such thing.
struct MetricInput {
    const Cloud* pred = nullptr;   // output of the last stage
    const Cloud* input = nullptr;  // the dataset item's input cloud
    const Cloud* gt = nullptr;     // ground-truth points (may be empty)
    const Mesh* mesh = nullptr;    // ground-truth mesh
    // Registration: T_target_source estimated and true, and the source cloud (for rms_deviation_m).
    const Pose* T_est = nullptr;
    const Pose* T_gt = nullptr;
    const Cloud* source = nullptr;
    // Keypoints of two views A and B, T_AB mapping B into A, and cloud B (visibility).
    const Keypoints* kp_a = nullptr;
    const Keypoints* kp_b = nullptr;
    const Pose* T_ab = nullptr;
    const Cloud* cloud_b = nullptr;
    const Alignment* alignment = nullptr;        // the last aligner's answer (with its statistics)
    std::map<std::string, double> stage_time_s;  // stage name -> wall time of its own call
    uint64_t seed = 0;
    int threads = 1;
    std::shared_ptr<MetricCache> cache;  // null: each metric computes for itself
    /// Sufficient statistics for the `pooled` table aggregate, by value name (filled by metrics).
    std::map<std::string, std::map<std::string, double>>* pool_stats = nullptr;
};

struct MetricInfo {
    std::string name;
    int version = 1;
    std::string doc;
    std::vector<ParamSpec> params;
    std::vector<MetricOutput> outputs;
    std::function<std::map<std::string, double>(const MetricInput&, const Params&)> compute;
};

/// One dataset item: what a run starts from, with its ground truth. A single cloud (`input`), or
/// a view of a sequence (`pose` set), or a pair of views A (`input`) and B (`input_b`) with
/// `T_ab` mapping B's points into A's frame (A is the registration target, B the source).
struct DatasetItem {
    std::string id;  // unique within the generator's item list
    Cloud input;
    Cloud gt;                              // ground-truth points in A's frame (may be empty)
    std::shared_ptr<const Mesh> mesh;      // ground-truth surface in A's frame (may be null)
    std::optional<Pose> pose;              // views of a sequence: T_world_view
    std::shared_ptr<const Cloud> input_b;  // pairs: view B, in its own frame
    std::optional<Pose> T_ab;              // pairs: T_A_B (= T_target_source)
    bool is_pair() const { return input_b != nullptr; }
};

struct DatasetInfo {
    std::string name;
    int version = 1;
    std::string doc;
    std::vector<ParamSpec> params;
    /// Item ids the generator produces for these params (e.g. one per shape or per view pair).
    std::function<std::vector<std::string>(const Params&)> items;
    /// Builds one item; must be a pure function of (params, item id, seed).
    std::function<DatasetItem(const Params&, const std::string& item, uint64_t seed)> make;
    /// Sequences only (else empty): T_world_view of every item of items(params), in that order,
    /// known without building the clouds. Lets a manifest pair views ("pairs": {"gap": 1} or
    /// {"max_distance_m": 10}); make() must then set DatasetItem::pose to the same pose.
    std::function<std::vector<Pose>(const Params&)> poses = {};
    /// Loaders read a public layout from disk (a `root` parameter): their items do not depend on
    /// the seed, and the conformance suite runs them on fixtures written in that layout.
    bool loader = false;
};

class Registry {
public:
    static Registry& get();
    bool add(MethodInfo info);
    bool add(MetricInfo info);
    bool add(DatasetInfo info);
    const MethodInfo* method(const std::string& name) const;
    const MetricInfo* metric(const std::string& name) const;
    const DatasetInfo* dataset(const std::string& name) const;
    /// The registered output that reports value `value_name`: the output of that name, or of the
    /// part before '@', or before '.' for per-stage outputs ("fscore@0.01" -> "fscore",
    /// "time_s.filter" -> "time_s").
    const MetricOutput* output_for(const std::string& value_name) const;
    const std::map<std::string, MethodInfo>& methods() const { return methods_; }
    const std::map<std::string, MetricInfo>& metrics() const { return metrics_; }
    const std::map<std::string, DatasetInfo>& datasets() const { return datasets_; }

private:
    std::map<std::string, MethodInfo> methods_;
    std::map<std::string, MetricInfo> metrics_;
    std::map<std::string, DatasetInfo> datasets_;
};

/// Sorted, comma-separated names of a registry map (for "unknown X; known: ..." errors).
template <class Map>
std::string known_names(const Map& m) {
    std::string s;
    for (const auto& kv : m) s += (s.empty() ? "" : ", ") + kv.first;
    return s;
}

/// Registers a cloud -> cloud method whose TYPE has `explicit TYPE(const Params&)`.
template <class T>
bool register_cloud_stage(std::string name, StageKind kind, int version, std::string doc,
                          std::vector<ParamSpec> params) {
    MethodInfo info{std::move(name),   kind,
                    version,           std::move(doc),
                    std::move(params), [](const Params& p) { return std::make_unique<T>(p); }};
    return Registry::get().add(std::move(info));
}

/// Registers a detector, descriptor or aligner whose TYPE has `explicit TYPE(const Params&)`.
/// Detectors get fixed_count_params() appended to their own.
template <class T>
bool register_method(std::string name, int version, std::string doc,
                     std::vector<ParamSpec> params) {
    MethodInfo info;
    info.name = std::move(name);
    info.version = version;
    info.doc = std::move(doc);
    info.params = std::move(params);
    auto make = [](const Params& p) { return std::make_unique<T>(p); };
    if constexpr (std::is_base_of_v<Detector, T>) {
        info.kind = StageKind::detector;
        for (auto& spec : fixed_count_params()) info.params.push_back(std::move(spec));
        info.make_detector = make;
    } else if constexpr (std::is_base_of_v<Descriptor, T>) {
        info.kind = StageKind::descriptor;
        info.make_descriptor = make;
    } else {
        static_assert(std::is_base_of_v<Aligner, T>, "a Detector, Descriptor or Aligner");
        info.kind = StageKind::aligner;
        info.make_aligner = make;
    }
    return Registry::get().add(std::move(info));
}

}  // namespace pcb

#define PCB_CONCAT_INNER(a, b) a##b
#define PCB_CONCAT(a, b) PCB_CONCAT_INNER(a, b)

/// PCB_REGISTER_FILTER("voxel_grid_pcl", VoxelGridPcl, 1, "doc", param(...), param(...));
#define PCB_REGISTER_FILTER(NAME, TYPE, VERSION, DOC, ...)                                       \
    static const bool PCB_CONCAT(pcb_registered_, __LINE__) = ::pcb::register_cloud_stage<TYPE>( \
        NAME, ::pcb::StageKind::filter, VERSION, DOC, {__VA_ARGS__})
#define PCB_REGISTER_UPSAMPLER(NAME, TYPE, VERSION, DOC, ...)                                    \
    static const bool PCB_CONCAT(pcb_registered_, __LINE__) = ::pcb::register_cloud_stage<TYPE>( \
        NAME, ::pcb::StageKind::upsampler, VERSION, DOC, {__VA_ARGS__})
/// PCB_REGISTER_DETECTOR("iss", Iss, 1, "doc", param(...)); likewise DESCRIPTOR and ALIGNER.
#define PCB_REGISTER_DETECTOR(NAME, TYPE, VERSION, DOC, ...)  \
    static const bool PCB_CONCAT(pcb_registered_, __LINE__) = \
        ::pcb::register_method<TYPE>(NAME, VERSION, DOC, {__VA_ARGS__})
#define PCB_REGISTER_DESCRIPTOR PCB_REGISTER_DETECTOR
#define PCB_REGISTER_ALIGNER PCB_REGISTER_DETECTOR
