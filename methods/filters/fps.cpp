// fps: farthest point sampling (core/fps.hpp): exactly `points` points (or ratio * N, rounded),
// greedily each the point farthest from those already picked. The first pick is the first
// finite input point (index 0 for a finite cloud), as Open3D's FarthestPointDownSample does, so
// the result does not depend on the seed and is fully deterministic (ties to the lowest index;
// threads change nothing). Asking for more points than the input has keeps them all, as
// random_sample does. Output in pick order (every prefix is itself a farthest point sample),
// with every field of the picked points. Non-finite points are never picked.
#include "core/fps.hpp"

#include <algorithm>
#include <cmath>

#include "core/error.hpp"
#include "core/registry.hpp"
#include "methods/filters/filter_util.hpp"

namespace pcb {
namespace {

struct Fps final : CloudStage {
    int64_t points;
    double ratio;
    explicit Fps(const Params& p) : points(p.integer("points")), ratio(p.real("ratio")) {}

    Cloud apply(const Cloud& input, Context& ctx) const override {
        if (input.empty()) throw Error("fps: empty input cloud");
        const std::vector<size_t> finite = finite_indices(input);  // of each candidate
        std::vector<Vec3f> candidates;
        candidates.reserve(finite.size());
        for (size_t i : finite) candidates.push_back(input.points[i]);
        const size_t keep = count_to_keep(points, ratio, candidates.size());
        const std::vector<size_t> picks =
            farthest_point_sample(candidates, keep, 0, std::max(1, ctx.threads));
        Cloud out = input.empty_like(keep);
        for (size_t k : picks) out.push_from(input, finite[k]);
        return out;
    }
};

PCB_REGISTER_FILTER("fps", Fps, 1,
                    "farthest point sampling: exact count, first pick = first point, pick order",
                    param("points", 0, at_least(0),
                          "points to keep; 0 = use ratio (more than the input keeps all)",
                          "points"),
                    param("ratio", 0.5, in_open_closed(0.0, 1.0),
                          "share of points to keep when points = 0 (rounded to nearest)"));

}  // namespace
}  // namespace pcb
