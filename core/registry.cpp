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
                  "detections (USIP's protocol)")};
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
