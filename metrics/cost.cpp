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

const bool registered_points_out = Registry::get().add(
    MetricInfo{"points_out",
               1,
               "number of points the last stage returned",
               {},
               {{"points_out", Direction::none, "points", "size of the method output"}},
               points_out});

const bool registered_points_in =
    Registry::get().add(MetricInfo{"points_in",
                                   1,
                                   "number of points of the dataset item's input cloud",
                                   {},
                                   {{"points_in", Direction::none, "points", "size of the input"}},
                                   points_in});

const bool registered_time = Registry::get().add(MetricInfo{
    "time_s",
    1,
    "wall time of the stages' own calls (not loading or conversion for the harness)",
    {},
    {{"time_s", Direction::lower, "s", "sum over stages; time_s.<stage> per stage", true, true}},
    time_s});

}  // namespace
}  // namespace pcb
