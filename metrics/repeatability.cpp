// Keypoint repeatability between two views A and B (docs/metrics.md "Keypoint repeatability"):
// `repeatability` (USIP eval_rep.m) and `repeatability_visible` (Tombari et al.).
#include <cmath>
#include <limits>
#include <memory>

#include "core/error.hpp"
#include "core/knn.hpp"
#include "core/registry.hpp"
#include "metrics/cache.hpp"
#include "metrics/pooling.hpp"

namespace pcb {
namespace {

// Points mapped into A's frame by T_AB, with NN look-ups; distances in double from the mapped
// double coordinates (the k-d tree only finds the index, on float copies).
class MappedSet {
public:
    MappedSet(const std::vector<Vec3f>& pts, const Pose& T_ab) {
        mapped_.reserve(pts.size());
        for (const auto& p : pts) mapped_.push_back(T_ab * p.cast<double>());
        mapped_f_.reserve(pts.size());
        for (const auto& p : mapped_) mapped_f_.push_back(p.cast<float>());
        if (!mapped_f_.empty()) tree_ = std::make_unique<KdTree>(mapped_f_);
    }
    MappedSet(const MappedSet&) = delete;  // the tree refers to mapped_f_
    MappedSet& operator=(const MappedSet&) = delete;

    /// min over mapped points m of ||q - m||; +inf when the set is empty.
    double nearest_dist(const Vec3f& q) const {
        if (!tree_) return std::numeric_limits<double>::infinity();
        return (q.cast<double>() - mapped_[tree_->nearest(q)]).norm();
    }

private:
    std::vector<Vec3d> mapped_;
    std::vector<Vec3f> mapped_f_;
    std::unique_ptr<KdTree> tree_;
};

void require_keypoints(const MetricInput& in, const std::string& metric) {
    if (!in.kp_a) throw Error(metric + ": no keypoints K_A of view A (kp_a)");
    if (in.kp_a->points.empty()) throw Error(metric + ": K_A is empty (no keypoints in view A)");
    if (!in.kp_b) throw Error(metric + ": no keypoints K_B of view B (kp_b)");
    if (!in.T_ab) throw Error(metric + ": no pose T_AB mapping view B into A");
}

// Share of a in K_A with min_b ||a - T_AB b|| < eps (strict; USIP eval_rep.m: "< inlier_radius").
std::map<std::string, double> repeatability(const MetricInput& in, const Params& params) {
    require_keypoints(in, "repeatability");
    const double eps = params.real("eps");
    const MappedSet kb(in.kp_b->points, *in.T_ab);
    double repeatable = 0;
    for (const auto& a : in.kp_a->points) repeatable += kb.nearest_dist(a) < eps ? 1 : 0;
    const double n = static_cast<double>(in.kp_a->size());
    add_pool_stats(in, "repeatability", {{"repeatable", repeatable}, {"keypoints", n}});
    return {{"repeatability", repeatable / n}};
}

// Tombari: only keypoints a whose neighbourhood is visible in B (some point of cloud B, mapped
// by T_AB, closer than visible_radius to a) count, in the numerator and the denominator.
std::map<std::string, double> repeatability_visible(const MetricInput& in, const Params& params) {
    require_keypoints(in, "repeatability_visible");
    if (!in.cloud_b || in.cloud_b->empty())
        throw Error("repeatability_visible: no cloud of view B (cloud_b) to test visibility");
    const double eps = params.real("eps"), visible_radius = params.real("visible_radius");
    const MappedSet kb(in.kp_b->points, *in.T_ab), cb(in.cloud_b->points, *in.T_ab);
    double visible = 0, repeatable = 0;
    for (const auto& a : in.kp_a->points) {
        if (!(cb.nearest_dist(a) < visible_radius)) continue;
        visible += 1;
        repeatable += kb.nearest_dist(a) < eps ? 1 : 0;
    }
    add_pool_stats(in, "repeatability_visible", {{"repeatable", repeatable}, {"visible", visible}});
    std::map<std::string, double> out = {{"repeatability_abs", repeatable},
                                         {"visible_keypoints", visible}};
    if (visible > 0) out["repeatability_visible"] = repeatable / visible;  // else 0/0: absent
    return out;
}

ParamSpec eps_param() {
    return param("eps", 0.5, positive(),
                 "a keypoint of A is repeatable when a mapped keypoint of B is closer than eps "
                 "(USIP: 0.5 m on KITTI; Tombari: 2x mesh resolution)",
                 "cloud units");
}

PCB_REGISTER_METRIC(
    "repeatability", repeatability, 1,
    "share of keypoints a of K_A with min_b ||a - T_AB b|| < eps over keypoints b of K_B "
    "(T_AB maps B into A; USIP, default). Mean over pairs is the paper's repeatability; "
    "pooled = all repeatable / all keypoints. Needs kp_a (non-empty), kp_b, T_ab",
    params(eps_param()),
    output("repeatability", Direction::higher, "", "share of repeatable keypoints of A")
        .pooled(pool_ratio("repeatable", "keypoints")));
PCB_REGISTER_METRIC(
    "repeatability_visible", repeatability_visible, 1,
    "repeatability over the keypoints of A visible in B only (Tombari): a counts when some "
    "point of cloud_b mapped by T_AB is closer than visible_radius to it. "
    "repeatability_visible is absent when no keypoint is visible (0/0). Needs kp_a, kp_b, "
    "T_ab, cloud_b",
    params(eps_param(),
           param("visible_radius", 0.5, positive(),
                 "a keypoint of A is visible when a mapped point of cloud B is closer than this",
                 "cloud units")),
    output("repeatability_visible", Direction::higher, "",
           "repeatable visible keypoints / visible keypoints")
        .pooled(pool_ratio("repeatable", "visible")),
    output("repeatability_abs", Direction::higher, "keypoints",
           "number of repeatable visible keypoints of A"),
    output("visible_keypoints", Direction::none, "keypoints",
           "number of keypoints of A visible in B"));

}  // namespace
}  // namespace pcb
