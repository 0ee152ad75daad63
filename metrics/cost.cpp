// Cost metrics (docs/metrics.md "Cost"): points_in, points_out and time_s (sum of the stages' own
// wall time, plus one time_s.<stage> value per stage).
#include "core/registry.hpp"

namespace pcb {
namespace {

std::map<std::string, double> points_out(const MetricInput& in, const Params&) {
    return {{"points_out", in.pred ? static_cast<double>(in.pred->size()) : 0.0}};
}

std::map<std::string, double> points_in(const MetricInput& in, const Params&) {
    return {{"points_in", in.input ? static_cast<double>(in.input->size()) : 0.0}};
}

std::map<std::string, double> time_s(const MetricInput& in, const Params&) {
    std::map<std::string, double> out;
    double total = 0.0;
    for (const auto& [stage, seconds] : in.stage_time_s) {
        out["time_s." + stage] = seconds;
        total += seconds;
    }
    out["time_s"] = total;
    return out;
}

PCB_REGISTER_METRIC("points_out", points_out, 1, "number of points the last stage returned",
                    params(),
                    output("points_out", Direction::none, "points", "size of the method output"));

PCB_REGISTER_METRIC("points_in", points_in, 1, "number of points of the dataset item's input cloud",
                    params(), output("points_in", Direction::none, "points", "size of the input"));

PCB_REGISTER_METRIC(
    "time_s", time_s, 1,
    "wall time of the stages' own calls (not loading or conversion for the harness)", params(),
    output("time_s", Direction::lower, "s", "sum over stages; time_s.<stage> per stage")
        .timing_value()
        .for_each_stage());

}  // namespace
}  // namespace pcb
