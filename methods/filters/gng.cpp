// gng: Growing Neural Gas as a filter (papers/000, docs/protocols.md A). The output cloud is the
// trained network's neurons; each takes the normal, colour and intensity of its nearest input
// point (the fields the input has). The topology (edge list) is not part of a Cloud: call
// grow_gng (gng.hpp) for it; the record gets its size as counts "edges".
#include "kernels/gng/gng.hpp"

#include <algorithm>
#include <string>

#include "core/error.hpp"
#include "core/knn.hpp"
#include "core/registry.hpp"

namespace pcb {
namespace {

Constraint unit_interval_open_above() {  // [0, 1)
    Constraint c = in_range(0.0, 1.0);
    c.max_exclusive = true;
    return c;
}

GngConfig config_from(const Params& p) {
    GngConfig c;
    c.neurons = p.integer("neurons");
    c.lambda = p.integer("lambda");
    c.eps_b = p.real("eps_b");
    c.eps_n = p.real("eps_n");
    c.max_age = p.integer("max_age");
    c.alpha = p.real("alpha");
    c.beta = p.real("beta");
    c.max_signals = p.integer("max_signals");
    return c;
}

// Single-threaded: one signal depends on all before it, and the output does not depend on
// Context::threads.
struct Gng final : CloudStage {
    GngConfig cfg;
    explicit Gng(const Params& p) : cfg(config_from(p)) {}

    Cloud apply(const Cloud& input, Context& ctx) const override {
        if (input.empty()) throw Error("gng: empty input cloud");
        // At most one neuron per input point: beyond that, neurons are nearest to no input point
        // and only sit on edges (and the conformance suite's 400-point cloud stays quick).
        GngConfig run = cfg;
        run.neurons = std::min<int64_t>(cfg.neurons, std::max<int64_t>(2, input.size()));
        const GngNetwork net = grow_gng(input.points, run, ctx.seed);
        const KdTree tree(input.points);
        Cloud out = input.empty_like(net.positions.size());
        for (const Vec3f& w : net.positions) {
            out.push_from(input, tree.nearest(w));
            out.points.back() = w;
        }
        ctx.counts["signals"] = static_cast<double>(net.signals_used);
        ctx.counts["edges"] = static_cast<double>(net.edges.size());
        ctx.counts["neurons"] = static_cast<double>(net.positions.size());
        ctx.counts["neurons_removed"] = static_cast<double>(net.neurons_removed);
        return out;
    }
};

const GngConfig kDefaults;

PCB_REGISTER_FILTER(
    "gng", Gng, 1,
    "Growing Neural Gas (Fritzke 1995; grid, lazy decay and heap of Fiser et al. 2013): neuron "
    "positions, each with the fields of its nearest input point; stops at `neurons` (at most the "
    "input's point count) or max_signals; the edge list is available from grow_gng "
    "(kernels/gng/gng.hpp)",
    // The upper bound is GngConfig::check()'s (kernels/gng/gng_trainer.cpp).
    param("neurons", static_cast<int>(kDefaults.neurons),
          in_range(2, static_cast<double>(int64_t{1} << 31)),
          "network size at which training stops, at most the input's point count (papers/000: "
          "5000, 10000, 20000)",
          "neurons"),
    param("lambda", static_cast<int>(kDefaults.lambda), at_least(1),
          "signals per neuron insertion, the paper's patterns (250, 500, 1000)", "signals"),
    param("eps_b", kDefaults.eps_b, in_range(0.0, 1.0),
          "winner step towards the signal, fraction of the distance (Fritzke 1995)"),
    param("eps_n", kDefaults.eps_n, in_range(0.0, 1.0),
          "step of the winner's topological neighbours (Fritzke 1995)"),
    param("max_age", static_cast<int>(kDefaults.max_age), at_least(1),
          "edges older than this are removed; age counts wins of an end (Fritzke 1995 a_max)",
          "wins"),
    param("alpha", kDefaults.alpha, in_range(0.0, 1.0),
          "error factor of the two neurons an insertion splits (Fritzke 1995)"),
    param("beta", kDefaults.beta, unit_interval_open_above(),
          "per-signal error decay fraction, E *= 1 - beta (1 - Fritzke's d = 0.995)"),
    param("max_signals", static_cast<int>(kDefaults.max_signals), at_least(0),
          "signal limit; 0 = 4 * neurons * lambda, a safety cap", "signals"));

}  // namespace
}  // namespace pcb
