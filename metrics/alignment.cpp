// What the aligner reports about its own work (docs/metrics.md "Transform errors": mean
// inlier_ratio and ransac_iterations over the successful pairs of a table cell).
#include "core/error.hpp"
#include "core/registry.hpp"

namespace pcb {
namespace {

const Alignment& alignment_of(const MetricInput& in, const std::string& metric) {
    if (!in.alignment) throw Error(metric + ": the run has no aligner stage");
    return *in.alignment;
}

std::map<std::string, double> inlier_ratio(const MetricInput& in, const Params&) {
    const Alignment& a = alignment_of(in, "inlier_ratio");
    const double ratio = a.correspondences > 0 ? static_cast<double>(a.inliers) /
                                                     static_cast<double>(a.correspondences)
                                               : 0.0;
    return {{"inlier_ratio", ratio},
            {"inliers", static_cast<double>(a.inliers)},
            {"correspondences", static_cast<double>(a.correspondences)}};
}

std::map<std::string, double> ransac_iterations(const MetricInput& in, const Params&) {
    return {{"ransac_iterations",
             static_cast<double>(alignment_of(in, "ransac_iterations").ransac_iterations)}};
}

PCB_REGISTER_METRIC(
    "inlier_ratio", inlier_ratio, 1,
    "inliers / putative correspondences of the last aligner (0 without correspondences)", params(),
    output("inlier_ratio", Direction::higher, "", "inliers / putative correspondences"),
    output("inliers", Direction::none, "correspondences", "within the inlier threshold at the end"),
    output("correspondences", Direction::none, "correspondences", "putative matches"));

PCB_REGISTER_METRIC("ransac_iterations", ransac_iterations, 1,
                    "hypotheses the last aligner actually tried (0 for aligners without RANSAC)",
                    params(),
                    output("ransac_iterations", Direction::none, "trials", "RANSAC trials run"));

}  // namespace
}  // namespace pcb
