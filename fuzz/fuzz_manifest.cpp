// libFuzzer target: the manifest reader (harness/manifest.hpp load_plan: JSON parsing with line
// and column, schema validation with JSON pointers, grid/zip/sweep/pairs expansion, table and
// plot specs). The registry holds fakes of every kind registered here, so the target links the
// parser and the schema only.
#include <memory>
#include <string>
#include <vector>

#include "core/registry.hpp"
#include "fuzz_util.hpp"
#include "harness/manifest.hpp"

using namespace pcb;

namespace {

struct FakeStage final : CloudStage {
    explicit FakeStage(const Params&) {}
    Cloud apply(const Cloud& in, Context&) const override { return in; }
};
struct FakeDetector final : Detector {
    explicit FakeDetector(const Params&) {}
    Keypoints detect(const Cloud&, Context&) const override { return {}; }
};
struct FakeDescriptor final : Descriptor {
    explicit FakeDescriptor(const Params&) {}
    Features describe(const Cloud&, const Keypoints&, Context&) const override { return {}; }
};
struct FakeAligner final : Aligner {
    explicit FakeAligner(const Params&) {}
    Alignment align(const View&, const View&, const Pose& initial, Context&) const override {
        return {initial};
    }
};

PCB_REGISTER_FILTER("f", FakeStage, 1, "fake filter",
                    param("leaf_m", 0.1, positive(), "a length", "m"),
                    param("k", 5, at_least(1), "a count"),
                    param("mode", "a", one_of({"a", "b"}), "a choice"),
                    param("on", false, "a flag"));
PCB_REGISTER_UPSAMPLER("u", FakeStage, 1, "fake upsampler",
                       param("ratio", 4.0, in_open_closed(0.0, 64.0), "a ratio"));
PCB_REGISTER_FILTER("x", FakeStage, 1, "fake filter with extra parameters",
                    extra_params("anything"));
PCB_REGISTER_DETECTOR("d", FakeDetector, 1, "fake detector",
                      param("radius_m", 0.1, positive(), "a radius", "m"));
PCB_REGISTER_DESCRIPTOR("s", FakeDescriptor, 1, "fake descriptor",
                        param("radius_m", 0.2, positive(), "a radius", "m"));
PCB_REGISTER_ALIGNER("a", FakeAligner, 1, "fake aligner",
                     param("inlier_threshold_m", 1.0, positive(), "a threshold", "m"));

std::vector<std::string> views(const Params& p) {
    std::vector<std::string> out;
    for (int64_t i = 0; i < p.integer("views"); ++i) out.push_back("v" + std::to_string(i));
    return out;
}
DatasetItem no_item(const Params&, const std::string& item, uint64_t) { return {item}; }
std::vector<Pose> line_poses(const Params& p) {
    std::vector<Pose> out;
    for (int64_t i = 0; i < p.integer("views"); ++i)
        out.push_back(Pose(Eigen::Translation3d(p.real("spacing_m") * i, 0, 0)));
    return out;
}
PCB_REGISTER_GENERATOR("seq", sequence_source(views, no_item, line_poses), 1, "fake sequence",
                       param("views", 4, in_range(1, 40), "views"),
                       param("spacing_m", 1.0, positive(), "spacing", "m"));
PCB_REGISTER_GENERATOR("one", items_source(views, no_item), 1, "fake items",
                       param("views", 1, in_range(1, 40), "items"));

std::map<std::string, double> fake_metric(const MetricInput&, const Params&) { return {}; }
PCB_REGISTER_METRIC("m", fake_metric, 1, "fake metric",
                    params(param("tau", 0.01, positive(), "a threshold")),
                    output("m", Direction::lower, "", "a value")
                        .pooled([](const std::vector<std::map<std::string, double>>&) {
                            return 0.0;
                        }),
                    output("n", Direction::higher, "", "another"));
PCB_REGISTER_METRIC("t", fake_metric, 1, "fake timing", params(),
                    output("t", Direction::lower, "s", "a time").timing_value().for_each_stage());

// An upper bound of the runs a document can expand to: the product of its lists' lengths.
// Inputs beyond 1e5 are skipped: expansion is linear in that product by construction, and a
// million-run plan is a slow input, not a finding.
double list_product(const ojson& v) {
    double p = 1.0;
    if (v.is_array()) p *= std::max<size_t>(1, v.size());
    if (v.is_structured())
        for (const auto& x : v) p *= list_product(x);
    return std::min(p, 1e18);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    const ojson parsed = ojson::parse(text, nullptr, false);
    if (!parsed.is_discarded() && list_product(parsed) > 1e5) return 0;
    const std::string path = fuzz::write_input(data, size, "manifest.json");
    fuzz::expect_value_or_error([&] { load_plan(path); });
    std::remove(path.c_str());
    return 0;
}
