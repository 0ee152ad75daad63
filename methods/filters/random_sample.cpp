// random_sample: a seeded uniform subset without replacement, in input order. Written here
// rather than wrapping pcl::RandomSample so the draw comes from Context::seed alone.
#include <algorithm>
#include <cmath>
#include <numeric>

#include "core/error.hpp"
#include "core/random.hpp"
#include "core/registry.hpp"
#include "methods/filters/filter_util.hpp"

namespace pcb {
namespace {

struct RandomSample final : CloudStage {
    int64_t points;
    double ratio;
    explicit RandomSample(const Params& p) : points(p.integer("points")), ratio(p.real("ratio")) {}

    Cloud apply(const Cloud& input, Context& ctx) const override {
        if (input.empty()) throw Error("random_sample: empty input cloud");
        const size_t n = input.size();
        const size_t keep = count_to_keep(points, ratio, n);
        // Our own index draw: std::uniform_int_distribution's output is implementation-defined,
        // so it would not give the same subset on every standard library.
        auto rng = ctx.rng();
        const std::vector<size_t> index = random_subset_indices(n, keep, rng);
        Cloud out = input.empty_like(keep);
        for (size_t i : index) out.push_from(input, i);
        return out;
    }
};

PCB_REGISTER_FILTER("random_sample", RandomSample, 1,
                    "seeded uniform random subset without replacement, input order kept",
                    param("points", 0, at_least(0),
                          "points to keep; 0 = use ratio (more than the input keeps all)",
                          "points"),
                    param("ratio", 0.5, in_open_closed(0.0, 1.0),
                          "share of points to keep when points = 0"));

}  // namespace
}  // namespace pcb
