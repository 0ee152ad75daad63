// Registry of methods, metrics and dataset generators, filled by static registrars in each
// adapter's .cpp (the pattern of small_gicp's engines). Look-ups by name; listings sorted.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <type_traits>
#include <variant>
#include <vector>

#include "core/params.hpp"
#include "core/stage.hpp"

namespace pcb {

/// The kinds of stage, in the order of a run's chain (see chain_rank) and of MethodFactory.
enum class StageKind { filter, upsampler, detector, descriptor, aligner };
const char* to_string(StageKind k);
/// The plural form that `pcbench list` prints and that names the adapters' folders
/// (methods/filters/, methods/detectors/, ...): "filters", "detectors", ...
const char* plural(StageKind k);
/// The rank of a kind in a chain: cloud stages (filters, upsamplers) 0, detector 1, descriptor
/// 2, aligner 3. A run's stages are in non-decreasing rank.
int chain_rank(StageKind kind);

/// A method's factory; which alternative it holds is the method's kind (StageKind's order).
template <class Interface>
using Make = std::function<std::unique_ptr<Interface>(const Params&)>;
struct FilterFactory {
    Make<CloudStage> make;
};
struct UpsamplerFactory {
    Make<CloudStage> make;
};
struct DetectorFactory {
    Make<Detector> make;
};
struct DescriptorFactory {
    Make<Descriptor> make;
};
struct AlignerFactory {
    Make<Aligner> make;
};
using MethodFactory = std::variant<FilterFactory, UpsamplerFactory, DetectorFactory,
                                   DescriptorFactory, AlignerFactory>;

struct MethodInfo {
    std::string name;
    int version = 1;  // bump when the output for the same params changes; part of the run id
    std::string doc;
    std::vector<ParamSpec> params;
    MethodFactory factory;
    std::string source;  // the file that registered it (__FILE__): a test checks its folder
    /// Detectors only: the detections do not depend on Context::seed (the class declares
    /// `static constexpr bool kSeedFree = true;`), so runs that differ only in the fixed-count
    /// parameters share one detection per view (harness/identity.hpp detection_cache_key).
    bool seed_free = false;

    StageKind kind() const { return static_cast<StageKind>(factory.index()); }
    bool is_cloud_stage() const { return chain_rank(kind()) == 0; }
    /// The method's stage for resolved parameters; pcb::Error when it is of another kind.
    std::unique_ptr<CloudStage> make_cloud_stage(const Params& p) const;
    std::unique_ptr<Detector> make_detector(const Params& p) const;
    std::unique_ptr<Descriptor> make_descriptor(const Params& p) const;
    std::unique_ptr<Aligner> make_aligner(const Params& p) const;
};

/// Parameters every detector has besides its own (appended at registration): the fixed-count
/// protocol of docs/metrics.md applied by the harness to the detector's output.
std::vector<ParamSpec> fixed_count_params();

enum class Direction { lower, higher, none };
const char* to_string(Direction d);

/// Combines the sufficient statistics of several runs into one pooled value.
using PoolFn = std::function<double(const std::vector<std::map<std::string, double>>&)>;

/// One value a metric reports. Names may carry a parameter suffix after '@' ("fscore@0.01").
/// Made by output(...), then marked with the named modifiers:
/// `output("nuc", Direction::lower, "", "std of the densities").pooled(pool_std)`.
struct MetricOutput {
    std::string name;
    Direction direction = Direction::lower;
    std::string unit;
    std::string doc;
    bool timing = false;     // wall-clock derived: varies between runs, excluded from determinism
    bool per_stage = false;  // also reported as "<name>.<stage>" for each stage
    PoolFn pool = {};        // set when the value has a pooled form (all points of all runs)

    /// The value has a pooled form (tables' "pooled" aggregate), computed by `fn`.
    MetricOutput& pooled(PoolFn fn) {
        pool = std::move(fn);
        return *this;
    }
    /// Wall-clock derived (left out of determinism checks and comparisons of records).
    MetricOutput& timing_value() {
        timing = true;
        return *this;
    }
    /// Also reported per stage, as "<name>.<stage>".
    MetricOutput& for_each_stage() {
        per_stage = true;
        return *this;
    }
};
MetricOutput output(std::string name, Direction direction, std::string unit, std::string doc);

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

using MetricFn = std::function<std::map<std::string, double>(const MetricInput&, const Params&)>;

struct MetricInfo {
    std::string name;
    int version = 1;
    std::string doc;
    std::vector<ParamSpec> params;
    std::vector<MetricOutput> outputs;
    MetricFn compute;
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

/// Generators make their items from the seed; loaders read a public layout from disk (a `root`
/// parameter): their items do not depend on the seed, and the conformance suite runs them on
/// fixtures written in that layout.
enum class DatasetKind { generator, loader };
const char* to_string(DatasetKind k);

/// What a dataset makes: its item ids, one item, and (sequences only) the items' poses.
struct DatasetSource {
    /// Item ids for these params (e.g. one per shape or per view pair).
    std::function<std::vector<std::string>(const Params&)> items;
    /// Builds one item; must be a pure function of (params, item id, seed).
    std::function<DatasetItem(const Params&, const std::string& item, uint64_t seed)> make;
    /// Sequences only (else empty): T_world_view of every item of items(params), in that order,
    /// known without building the clouds. Lets a manifest pair views ("pairs": {"gap": 1} or
    /// {"max_distance_m": 10}); make() must then set DatasetItem::pose to the same pose.
    std::function<std::vector<Pose>(const Params&)> poses = {};
};
/// Items without poses / a sequence of posed views.
DatasetSource items_source(decltype(DatasetSource::items) items,
                           decltype(DatasetSource::make) make);
DatasetSource sequence_source(decltype(DatasetSource::items) items,
                              decltype(DatasetSource::make) make,
                              decltype(DatasetSource::poses) poses);

struct DatasetInfo {
    std::string name;
    DatasetKind kind = DatasetKind::generator;
    int version = 1;
    std::string doc;
    std::vector<ParamSpec> params;
    DatasetSource source;
    bool is_loader() const { return kind == DatasetKind::loader; }
    std::vector<std::string> items(const Params& p) const { return source.items(p); }
    DatasetItem make(const Params& p, const std::string& item, uint64_t seed) const {
        return source.make(p, item, seed);
    }
    bool is_sequence() const { return static_cast<bool>(source.poses); }
    std::vector<Pose> poses(const Params& p) const { return source.poses(p); }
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

/// Registers a method whose TYPE (a CloudStage, Detector, Descriptor or Aligner) has
/// `explicit TYPE(const Params&)`; the factory alternative F fixes its kind. Detectors get
/// fixed_count_params() appended to their own.
template <class T, class = void>
struct declares_seed_free : std::false_type {};
template <class T>
struct declares_seed_free<T, std::void_t<decltype(T::kSeedFree)>>
    : std::bool_constant<T::kSeedFree> {};

template <class F, class T>
bool register_method(std::string name, int version, std::string doc, std::vector<ParamSpec> params,
                     std::string source) {
    if constexpr (std::is_same_v<F, DetectorFactory>)
        for (auto& spec : fixed_count_params()) params.push_back(std::move(spec));
    MethodInfo info{std::move(name),
                    version,
                    std::move(doc),
                    std::move(params),
                    F{[](const Params& p) { return std::make_unique<T>(p); }},
                    std::move(source)};
    if constexpr (std::is_same_v<F, DetectorFactory>) info.seed_free = declares_seed_free<T>::value;
    return Registry::get().add(std::move(info));
}

/// The parameter list of a metric or dataset registration (a macro argument: the commas of
/// `params(a, b)` are inside its parentheses).
template <class... Specs>
std::vector<ParamSpec> params(Specs... specs) {
    return {std::move(specs)...};
}

bool register_metric(std::string name, MetricFn compute, int version, std::string doc,
                     std::vector<ParamSpec> params, std::vector<MetricOutput> outputs);
bool register_dataset(std::string name, DatasetKind kind, DatasetSource source, int version,
                      std::string doc, std::vector<ParamSpec> params);

}  // namespace pcb

#define PCB_CONCAT_INNER(a, b) a##b
#define PCB_CONCAT(a, b) PCB_CONCAT_INNER(a, b)
#define PCB_REGISTER_AS(FACTORY, NAME, TYPE, VERSION, DOC, ...) \
    static const bool PCB_CONCAT(pcb_registered_, __LINE__) =   \
        ::pcb::register_method<::pcb::FACTORY, TYPE>(NAME, VERSION, DOC, {__VA_ARGS__}, __FILE__)

/// PCB_REGISTER_FILTER("voxel_grid_pcl", VoxelGridPcl, 1, "doc", param(...), param(...));
/// likewise UPSAMPLER, DETECTOR, DESCRIPTOR and ALIGNER.
#define PCB_REGISTER_FILTER(...) PCB_REGISTER_AS(FilterFactory, __VA_ARGS__)
#define PCB_REGISTER_UPSAMPLER(...) PCB_REGISTER_AS(UpsamplerFactory, __VA_ARGS__)
#define PCB_REGISTER_DETECTOR(...) PCB_REGISTER_AS(DetectorFactory, __VA_ARGS__)
#define PCB_REGISTER_DESCRIPTOR(...) PCB_REGISTER_AS(DescriptorFactory, __VA_ARGS__)
#define PCB_REGISTER_ALIGNER(...) PCB_REGISTER_AS(AlignerFactory, __VA_ARGS__)

/// PCB_REGISTER_METRIC("nuc", nuc, 1, "doc", params(param(...), ...), output(...), ...);
/// the compute function `nuc(const MetricInput&, const Params&)` returns the values by name.
#define PCB_REGISTER_METRIC(NAME, COMPUTE, VERSION, DOC, PARAMS, ...) \
    static const bool PCB_CONCAT(pcb_registered_, __LINE__) =         \
        ::pcb::register_metric(NAME, COMPUTE, VERSION, DOC, PARAMS, {__VA_ARGS__})

/// PCB_REGISTER_GENERATOR("mesh_sample", items_source(items, make), 1, "doc", param(...), ...);
/// PCB_REGISTER_LOADER likewise, for datasets read from disk.
#define PCB_REGISTER_DATASET_AS(KIND, NAME, SOURCE, VERSION, DOC, ...)                 \
    static const bool PCB_CONCAT(pcb_registered_, __LINE__) = ::pcb::register_dataset( \
        NAME, ::pcb::DatasetKind::KIND, SOURCE, VERSION, DOC, {__VA_ARGS__})
#define PCB_REGISTER_GENERATOR(...) PCB_REGISTER_DATASET_AS(generator, __VA_ARGS__)
#define PCB_REGISTER_LOADER(...) PCB_REGISTER_DATASET_AS(loader, __VA_ARGS__)
