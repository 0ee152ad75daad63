// pass_through: PCL 1.13 PassThrough's semantics (filters/impl/passthrough.hpp) on one axis, or
// on two at once. A point is inside when min_m <= v <= max_m (inclusive, compared in float as
// PCL's float limits are) on `axis` and, when axis2 is set, min2_m <= v <= max2_m on axis2: an
// axis-aligned box, as the pass-through of papers/001 Algorithm 1 (x and y limits in one pass;
// the paper writes strict inequalities, PCL and we keep the limits themselves). `negative` keeps
// the points outside the box instead (the complement among finite points: for two axes this is
// not two chained negative PassThroughs, which would keep only points outside on both).
// Non-finite points are always removed, as PCL does. Input order and every field are kept.
#include <cmath>

#include "core/error.hpp"
#include "core/registry.hpp"

namespace pcb {
namespace {

int axis_index(const std::string& name) { return name == "x" ? 0 : name == "y" ? 1 : 2; }

struct Limit {
    int axis = -1;  // -1: unused
    float lo = 0.f, hi = 0.f;
    bool inside(const Vec3f& p) const { return axis < 0 || (p[axis] >= lo && p[axis] <= hi); }
};

Limit make_limit(const std::string& axis, double lo, double hi, const char* names) {
    if (!(lo <= hi))
        throw Error(std::string("pass_through: ") + names + " must satisfy min <= max, got " +
                    std::to_string(lo) + " > " + std::to_string(hi));
    return Limit{axis_index(axis), static_cast<float>(lo), static_cast<float>(hi)};
}

struct PassThrough final : CloudStage {
    Limit first, second;
    bool negative;
    explicit PassThrough(const Params& p)
        : first(make_limit(p.str("axis"), p.real("min_m"), p.real("max_m"), "min_m/max_m")),
          negative(p.boolean("negative")) {
        const std::string axis2 = p.str("axis2");
        if (axis2 == p.str("axis"))
            throw Error("pass_through: axis2 must differ from axis (both are '" + axis2 + "')");
        if (axis2 != "none")
            second = make_limit(axis2, p.real("min2_m"), p.real("max2_m"), "min2_m/max2_m");
    }

    Cloud apply(const Cloud& input, Context&) const override {
        if (input.empty()) throw Error("pass_through: empty input cloud");
        Cloud out = input.empty_like(input.size());
        for (size_t i = 0; i < input.size(); ++i) {
            const Vec3f& p = input.points[i];
            if (!p.allFinite()) continue;
            if ((first.inside(p) && second.inside(p)) != negative) out.push_from(input, i);
        }
        return out;
    }
};

PCB_REGISTER_FILTER(
    "pass_through", PassThrough, 1,
    "PCL PassThrough: keep points with min <= coordinate <= max on one axis (or a box on two)",
    param("axis", "z", one_of({"x", "y", "z"}), "axis the limits apply to"),
    param("min_m", -1.0, any(), "lower limit on axis (kept, inclusive)", "m"),
    param("max_m", 1.0, any(), "upper limit on axis (kept, inclusive)", "m"),
    param("axis2", "none", one_of({"none", "x", "y", "z"}),
          "optional second axis: the kept region becomes a box on axis and axis2"),
    param("min2_m", -1.0, any(), "lower limit on axis2 (inclusive)", "m"),
    param("max2_m", 1.0, any(), "upper limit on axis2 (inclusive)", "m"),
    param("negative", false, "keep the points outside the limits instead (PCL's negative)"));

}  // namespace
}  // namespace pcb
