#include "core/registry.hpp"

#include "core/error.hpp"

namespace pcb {

const char* to_string(StageKind k) {
    switch (k) {
        case StageKind::filter:
            return "filter";
        case StageKind::upsampler:
            return "upsampler";
        case StageKind::detector:
            return "detector";
        case StageKind::descriptor:
            return "descriptor";
        case StageKind::aligner:
            return "aligner";
    }
    return "?";
}

const char* plural(StageKind k) {
    switch (k) {
        case StageKind::filter:
            return "filters";
        case StageKind::upsampler:
            return "upsamplers";
        case StageKind::detector:
            return "detectors";
        case StageKind::descriptor:
            return "descriptors";
        case StageKind::aligner:
            return "aligners";
    }
    return "?";
}

int chain_rank(StageKind kind) {
    switch (kind) {
        case StageKind::filter:
        case StageKind::upsampler:
            return 0;
        case StageKind::detector:
            return 1;
        case StageKind::descriptor:
            return 2;
        case StageKind::aligner:
            return 3;
    }
    return 0;
}

static_assert(
    std::variant_size_v<MethodFactory> == 5 &&
        std::is_same_v<
            std::variant_alternative_t<static_cast<size_t>(StageKind::filter), MethodFactory>,
            FilterFactory> &&
        std::is_same_v<
            std::variant_alternative_t<static_cast<size_t>(StageKind::upsampler), MethodFactory>,
            UpsamplerFactory> &&
        std::is_same_v<
            std::variant_alternative_t<static_cast<size_t>(StageKind::detector), MethodFactory>,
            DetectorFactory> &&
        std::is_same_v<
            std::variant_alternative_t<static_cast<size_t>(StageKind::descriptor), MethodFactory>,
            DescriptorFactory> &&
        std::is_same_v<
            std::variant_alternative_t<static_cast<size_t>(StageKind::aligner), MethodFactory>,
            AlignerFactory>,
    "MethodFactory's alternatives follow StageKind's order");

namespace {
[[noreturn]] void wrong_kind(const MethodInfo& m, const char* wanted) {
    throw Error("method '" + m.name + "' is a " + to_string(m.kind()) + ", not a " + wanted);
}
}  // namespace

std::unique_ptr<CloudStage> MethodInfo::make_cloud_stage(const Params& p) const {
    if (const auto* f = std::get_if<FilterFactory>(&factory)) return f->make(p);
    if (const auto* f = std::get_if<UpsamplerFactory>(&factory)) return f->make(p);
    wrong_kind(*this, "filter or upsampler");
}
std::unique_ptr<Detector> MethodInfo::make_detector(const Params& p) const {
    if (const auto* f = std::get_if<DetectorFactory>(&factory)) return f->make(p);
    wrong_kind(*this, "detector");
}
std::unique_ptr<Descriptor> MethodInfo::make_descriptor(const Params& p) const {
    if (const auto* f = std::get_if<DescriptorFactory>(&factory)) return f->make(p);
    wrong_kind(*this, "descriptor");
}
std::unique_ptr<Aligner> MethodInfo::make_aligner(const Params& p) const {
    if (const auto* f = std::get_if<AlignerFactory>(&factory)) return f->make(p);
    wrong_kind(*this, "aligner");
}

const char* to_string(DatasetKind k) { return k == DatasetKind::loader ? "loader" : "generator"; }

MetricOutput output(std::string name, Direction direction, std::string unit, std::string doc) {
    MetricOutput out;
    out.name = std::move(name);
    out.direction = direction;
    out.unit = std::move(unit);
    out.doc = std::move(doc);
    return out;
}

DatasetSource items_source(decltype(DatasetSource::items) items,
                           decltype(DatasetSource::make) make) {
    return {std::move(items), std::move(make), {}};
}
DatasetSource sequence_source(decltype(DatasetSource::items) items,
                              decltype(DatasetSource::make) make,
                              decltype(DatasetSource::poses) poses) {
    return {std::move(items), std::move(make), std::move(poses)};
}

const char* to_string(Direction d) {
    switch (d) {
        case Direction::lower:
            return "lower";
        case Direction::higher:
            return "higher";
        case Direction::none:
            return "none";
    }
    return "?";
}

std::vector<ParamSpec> fixed_count_params() {
    return {param("keypoints", 0, at_least(0),
                  "fixed-count protocol of keypoint repeatability: exactly this many keypoints, "
                  "the strongest "
                  "responses, padded with seeded random cloud points when fewer are detected "
                  "(counts keypoints_padded); 0 = every detection",
                  "keypoints"),
            param("keypoint_order", "response", one_of({"response", "random"}),
                  "with keypoints > 0: the strongest responses, or a seeded random draw among the "
                  "detections (USIP's protocol)"),
            added_later(param("keypoint_padding", true,
                              "with keypoints > 0: pad to exactly `keypoints` with seeded random "
                              "cloud points when fewer are detected (the fixed-count protocol); "
                              "false: at most `keypoints`, the selected detections only (a cap)"))};
}

Registry& Registry::get() {
    static Registry registry;
    return registry;
}

namespace {
template <class Map, class Info>
bool add_unique(Map& map, Info info, const char* what) {
    const std::string name = info.name;
    if (!map.emplace(name, std::move(info)).second)
        throw Error(std::string("duplicate ") + what + " registration: " + name);
    return true;
}
template <class Map>
auto find_in(const Map& map, const std::string& name) -> const typename Map::mapped_type* {
    auto it = map.find(name);
    return it == map.end() ? nullptr : &it->second;
}
}  // namespace

bool register_metric(std::string name, MetricFn compute, int version, std::string doc,
                     std::vector<ParamSpec> params, std::vector<MetricOutput> outputs) {
    return Registry::get().add(MetricInfo{std::move(name), version, std::move(doc),
                                          std::move(params), std::move(outputs),
                                          std::move(compute)});
}

bool register_dataset(std::string name, DatasetKind kind, DatasetSource source, int version,
                      std::string doc, std::vector<ParamSpec> params) {
    return Registry::get().add(DatasetInfo{std::move(name), kind, version, std::move(doc),
                                           std::move(params), std::move(source)});
}

bool Registry::add(MethodInfo info) { return add_unique(methods_, std::move(info), "method"); }
bool Registry::add(MetricInfo info) { return add_unique(metrics_, std::move(info), "metric"); }
bool Registry::add(DatasetInfo info) { return add_unique(datasets_, std::move(info), "dataset"); }
const MethodInfo* Registry::method(const std::string& name) const {
    return find_in(methods_, name);
}
const MetricInfo* Registry::metric(const std::string& name) const {
    return find_in(metrics_, name);
}
const DatasetInfo* Registry::dataset(const std::string& name) const {
    return find_in(datasets_, name);
}

const MetricOutput* Registry::output_for(const std::string& value_name) const {
    // "fscore@0.01" and "time_s.filter" are reported by the outputs "fscore" and "time_s".
    auto reports = [&](const MetricOutput& out) {
        const std::string& n = out.name;
        if (value_name == n) return true;
        if (value_name.size() <= n.size() || value_name.compare(0, n.size(), n) != 0) return false;
        return value_name[n.size()] == '@' || (out.per_stage && value_name[n.size()] == '.');
    };
    for (const auto& [name, info] : metrics_)
        for (const auto& out : info.outputs)
            if (reports(out)) return &out;
    return nullptr;
}

}  // namespace pcb
