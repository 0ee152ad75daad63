// Growing Neural Gas (Fritzke 1995, "A growing neural gas network learns topologies", NIPS 7)
// for point clouds, made fast as in Fišer, Faigl & Kulich 2013 ("Growing neural gas
// efficiently", Neurocomputing): a uniform grid for the two nearest neurons that adapts as
// the network grows (gng_grid.hpp), lazy error decay, and a max-error heap (gng_heap.hpp).
//
// One signal t = 1, 2, ... (Fritzke's steps, with every choice pinned down):
//  1. x = input[uniform_index(rng, n)], rng = std::mt19937_64(seed) (core/random.hpp).
//  2. s1, s2 = the two nearest neurons: smallest (sq_dist(x, w), index), lexicographically;
//     sq_dist is the float sum dx*dx + dy*dy + dz*dz below, so ties go to the lower index.
//  3. E_s1 += sq_dist(x, w_s1) (the float value, accumulated in double).
//  4. w_s1 += eps_b (x - w_s1); w_n += eps_n (x - w_n) for every topological neighbour n of s1
//     (move_toward, float arithmetic); the edges of s1 age by one.
//  5. Edge s1-s2 gets age 0 (created when missing); edges older than max_age are dropped; the
//     neurons left without an edge are removed in decreasing index order, each by moving the
//     last neuron into its slot (indices stay dense 0..size-1).
//  6. Every lambda signals, while size < neurons: q = the neuron of largest error, f = its
//     neighbour of largest error (ties: lower index); r = (w_q + w_f) * 0.5 joins q and f in
//     place of edge q-f; E_q *= alpha, E_f *= alpha, E_r = E_q (the new value).
//  7. Every error decays: E *= 1 - beta ("beta" is the per-signal decay fraction, Fritzke's
//     d = 1 - beta).
// The run starts with two neurons at input[uniform_index(rng, n)] drawn twice (before the first
// signal) and stops after the insertion step that finds size >= neurons, or after max_signals.
//
// Lazy decay (Fišer et al. 2013 keep a cycle counter per neuron; here one global factor does):
// neuron i stores e_i = E_i * scale, scale = (1 - beta)^-t. Step 7 is then `scale *= 1 / (1 -
// beta)` alone, step 3 adds d^2 * scale, step 6's alpha and E_r apply to e as they are, and all
// comparisons (q, f) are made on the stored e_i, whose order a global decay does not change, so
// the heap keyed by e stays valid without touching any neuron. scale would overflow a double after
// ~709 / beta signals (2e7 signals at beta = 0.005 reach (1 - beta)^-t = e^100000): whenever scale
// > 2^64 it and every e_i are multiplied by 2^-64, exact in binary floating point, and the heap is
// rebuilt. Compared with eager decay the true errors differ by rounding only (~1e-12 relative after
// 2e5 signals); a decision flips only where two errors tie to within that rounding.
#pragma once

#include <cstdint>
#include <memory>
#include <utility>
#include <vector>

#include "core/types.hpp"

namespace pcb {

/// Growing Neural Gas parameters. neurons/lambda default to the smallest configuration of
/// papers/000 (Table 1: 5000n/250p; also 10000n/500p, 20000n/1000p); the learning constants are
/// those of Fritzke's 1995 experiments (eps_b 0.2, eps_n 0.006, a_max 50, alpha 0.5, d 0.995),
/// which papers/000, citing him, does not restate.
struct GngConfig {
    int64_t neurons = 5000;   // stop size
    int64_t lambda = 250;     // signals per insertion (the paper's "patterns")
    double eps_b = 0.2;       // winner step, fraction of the way to the signal
    double eps_n = 0.006;     // step of the winner's topological neighbours
    int64_t max_age = 50;     // edges older than this (in winner steps of an end) are dropped
    double alpha = 0.5;       // error factor of q and f at an insertion
    double beta = 0.005;      // per-signal error decay fraction: E *= 1 - beta
    int64_t max_signals = 0;  // 0: signal_limit()'s safety cap
    /// Throws pcb::Error when a value is out of range.
    void check() const;
    /// The signal limit: max_signals, or when 0 a safety cap of 4 * neurons * lambda, so that a
    /// network whose removals keep pace with its insertions stops too (a growing one needs
    /// (neurons - 2) * lambda signals plus lambda per neuron removed).
    uint64_t signal_limit() const;
};

/// A trained network. Edges are (a, b) with a < b, sorted; every neuron has at least one.
struct GngNetwork {
    std::vector<Vec3f> positions;
    std::vector<std::pair<uint32_t, uint32_t>> edges;
    std::vector<double> errors;  // accumulated error of each neuron (decay applied)
    uint64_t signals_used = 0;
    uint64_t neurons_removed = 0;  // isolated neurons dropped along the way (step 5)
};

/// What one signal did (for tests that run two networks in lockstep).
struct GngStep {
    uint64_t signal = 0;              // t, from 1
    uint32_t input_index = 0;         // the signal's input point
    uint32_t winner = 0, second = 0;  // s1, s2 before any removal
    float winner_sq_dist = 0.f;
    bool inserted = false;
    uint32_t removed = 0;  // neurons removed at this signal
};

namespace gng_detail {
/// The squared distance both searches compare (float, fixed order, no FMA contraction in ISO C++).
inline float sq_dist(const Vec3f& a, const Vec3f& b) {
    const float dx = a.x() - b.x(), dy = a.y() - b.y(), dz = a.z() - b.z();
    return dx * dx + dy * dy + dz * dz;
}
/// w + eps * (x - w), per component in float.
inline Vec3f move_toward(const Vec3f& w, const Vec3f& x, float eps) {
    return Vec3f(w.x() + eps * (x.x() - w.x()), w.y() + eps * (x.y() - w.y()),
                 w.z() + eps * (x.z() - w.z()));
}
/// (a + b) * 0.5, per component in float: where an inserted neuron goes.
inline Vec3f midpoint(const Vec3f& a, const Vec3f& b) {
    return Vec3f((a.x() + b.x()) * 0.5f, (a.y() + b.y()) * 0.5f, (a.z() + b.z()) * 0.5f);
}
constexpr double kRescaleAbove = 0x1p64;  // lazy decay: scale > this triggers a rescale ...
constexpr double kRescaleBy = 0x1p-64;    // ... of scale and every stored error by this
}  // namespace gng_detail

/// The fast network, one signal at a time. `input` must outlive the trainer.
class GngTrainer {
public:
    GngTrainer(const std::vector<Vec3f>& input, const GngConfig& cfg, uint64_t seed);
    ~GngTrainer();
    GngTrainer(const GngTrainer&) = delete;
    GngTrainer& operator=(const GngTrainer&) = delete;

    bool done() const;
    GngStep step();  // one signal; call while !done()
    size_t size() const;
    uint64_t signals() const;
    std::vector<Vec3f> positions() const;  // neuron i at [i]
    /// The grid's answer for x on the current network: {s1, s2} as defined in step 2.
    std::pair<uint32_t, uint32_t> nearest_two(const Vec3f& x) const;
    /// The lazy-decay scale: E_i = e_i / scale (see above).
    double error_scale() const;
    size_t grid_cells() const;
    GngNetwork network() const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

/// Trains a network on `input` (non-empty) with signals drawn by `seed`; single-threaded.
GngNetwork grow_gng(const std::vector<Vec3f>& input, const GngConfig& cfg, uint64_t seed);

}  // namespace pcb
