// GNG (kernels/gng/gng.hpp) against its naive twin (tests/gng_naive.hpp): the grid's two
// nearest neurons are the linear scan's for every signal; with the same (lazy) bookkeeping the
// two networks are bit for bit the same; with eager decay they agree statistically. Plus the
// filter adapter and the parameter checks (the heap, cell lists and link lists:
// test_gng_parts.cpp).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <set>
#include <string>

#include "core/error.hpp"
#include "core/knn.hpp"
#include "core/random.hpp"
#include "core/registry.hpp"
#include "kernels/gng/gng.hpp"
#include "tests/gng_naive.hpp"

namespace pcb {
namespace {

using test::NaiveGng;

std::vector<Vec3f> sphere(size_t n, uint64_t seed, float radius = 1.f) {
    std::mt19937_64 rng(seed);
    std::vector<Vec3f> out;
    while (out.size() < n) {
        const Vec3d v(normal01(rng), normal01(rng), normal01(rng));
        if (v.norm() > 1e-9) out.push_back((v.normalized() * radius).cast<float>());
    }
    return out;
}

// A floor and a wall (a corner of a room, 2 m), plus a ball: surfaces as a scan sees them.
std::vector<Vec3f> corner_scene(size_t n, uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::vector<Vec3f> out;
    for (size_t i = 0; i < n; ++i) {
        const auto a = static_cast<float>(2.0 * uniform01(rng));
        const auto b = static_cast<float>(2.0 * uniform01(rng));
        const int part = static_cast<int>(uniform_index(rng, 3));
        out.push_back(part == 0 ? Vec3f(a, b, 0.f) : part == 1 ? Vec3f(a, 0.f, b) : Vec3f::Zero());
    }
    const auto ball = sphere(n / 3, seed + 1, 0.3f);
    for (size_t i = 0; i < n; ++i)
        if (out[i] == Vec3f::Zero()) out[i] = ball[i % ball.size()] + Vec3f(1.f, 1.f, 0.5f);
    return out;
}

// Integer lattice points: equal squared distances (ties) are everywhere.
std::vector<Vec3f> lattice(int side) {
    std::vector<Vec3f> out;
    for (int i = 0; i < side; ++i)
        for (int j = 0; j < side; ++j) out.emplace_back(static_cast<float>(i), j, 0.f);
    return out;
}

std::vector<Vec3f> cube(size_t n, uint64_t seed) {  // uniform in the unit cube
    std::mt19937_64 rng(seed);
    std::vector<Vec3f> out(n);
    for (auto& p : out) p = Vec3d(uniform01(rng), uniform01(rng), uniform01(rng)).cast<float>();
    return out;
}

GngConfig config(int64_t neurons, int64_t lambda, int64_t max_age = 50) {
    GngConfig c;
    c.neurons = neurons, c.lambda = lambda, c.max_age = max_age;
    return c;
}

struct Case {
    const char* name;
    std::vector<Vec3f> input;
    GngConfig cfg;
};

std::vector<Case> cases() {
    GngConfig fast_decay = config(300, 40, 3);  // short edge lives: neurons get removed
    fast_decay.beta = 0.05;                     // rescales every ~860 signals
    return {{"corner", corner_scene(5000, 1), config(400, 50)},
            {"corner_removals", corner_scene(3000, 2), fast_decay},
            {"lattice_ties", lattice(12), config(200, 20, 20)},
            {"one_point", {Vec3f(1.f, 2.f, 3.f)}, config(20, 10)},
            {"four_points", lattice(2), config(30, 10, 5)},
            {"sphere", sphere(4000, 3), config(300, 30)},
            {"cube_volume", cube(3000, 4), config(400, 10)}};  // degree 15: above LinkList's 14
}

TEST(GngGrid, TwoNearestAreTheLinearScansForEverySignalAndProbe) {
    for (const Case& c : cases()) {
        SCOPED_TRACE(c.name);
        GngTrainer fast(c.input, c.cfg, 7);
        std::mt19937_64 rng(99);
        size_t mismatches = 0, signals = 0;
        while (!fast.done()) {
            const std::vector<Vec3f> before = fast.positions();
            const GngStep s = fast.step();
            const auto want = NaiveGng::nearest_two(before, c.input[s.input_index]);
            mismatches += want != std::make_pair(s.winner, s.second);
            ++signals;
            if (signals % 97 == 0) {  // off-input probes, also outside the bounding box
                const Vec3f x = c.input[s.input_index] + Vec3f(static_cast<float>(normal01(rng)),
                                                               static_cast<float>(normal01(rng)),
                                                               static_cast<float>(normal01(rng)));
                mismatches += fast.nearest_two(x) != NaiveGng::nearest_two(fast.positions(), x);
            }
        }
        EXPECT_EQ(mismatches, 0u) << "over " << signals << " signals";
    }
}

void expect_same_network(const GngNetwork& a, const GngNetwork& b) {
    EXPECT_EQ(a.signals_used, b.signals_used);
    EXPECT_EQ(a.neurons_removed, b.neurons_removed);
    EXPECT_TRUE(a.positions == b.positions);
    EXPECT_TRUE(a.edges == b.edges);
    EXPECT_TRUE(a.errors == b.errors);  // bitwise, not approximately
}

TEST(GngFast, SameBookkeepingAsTheNaiveTwinGivesTheSameNetworkBitForBit) {
    for (const Case& c : cases()) {
        SCOPED_TRACE(c.name);
        GngTrainer fast(c.input, c.cfg, 5);
        NaiveGng naive(c.input, c.cfg, 5, /*lazy=*/true);
        size_t step_mismatches = 0;
        while (!fast.done() && !naive.done()) {
            const GngStep a = fast.step(), b = naive.step();
            step_mismatches += a.winner != b.winner || a.second != b.second ||
                               a.inserted != b.inserted || a.removed != b.removed;
        }
        EXPECT_EQ(step_mismatches, 0u);
        EXPECT_TRUE(fast.done() && naive.done());
        EXPECT_EQ(fast.error_scale(), naive.error_scale());
        GngNetwork want = naive.network();
        std::sort(want.edges.begin(), want.edges.end());
        expect_same_network(fast.network(), want);
        if (std::string(c.name) == "corner_removals") {
            EXPECT_GT(want.neurons_removed, 0u);
        }
    }
}

double mean(const std::vector<double>& v) {
    double s = 0.0;
    for (double x : v) s += x;
    return s / static_cast<double>(v.size());
}

double quantisation_error(const std::vector<Vec3f>& input, const std::vector<Vec3f>& neurons) {
    const KdTree tree(neurons);
    return mean(nn_distances(input, tree));
}

double neuron_spacing(const std::vector<Vec3f>& neurons) {  // mean distance to the nearest other
    const KdTree tree(neurons);
    std::vector<double> d;
    for (const auto& w : neurons) d.push_back((neurons[tree.knn(w, 2)[1]] - w).norm());
    return mean(d);
}

// Quantisation error, neuron spacing and neuron density (share per 0.5 m cell) within 1%.
void expect_same_statistics(const std::vector<Vec3f>& input, const GngNetwork& a,
                            const GngNetwork& b) {
    ASSERT_EQ(a.positions.size(), b.positions.size());
    const double qe_a = quantisation_error(input, a.positions);
    const double qe_b = quantisation_error(input, b.positions);
    EXPECT_NEAR(qe_a / qe_b, 1.0, 0.01) << qe_a << " vs " << qe_b;
    const double sp_a = neuron_spacing(a.positions), sp_b = neuron_spacing(b.positions);
    EXPECT_NEAR(sp_a / sp_b, 1.0, 0.01) << sp_a << " vs " << sp_b;
    std::map<int, double> share_a, share_b;
    auto cell = [](const Vec3f& p) {
        return static_cast<int>(p.x() * 2) * 100 + static_cast<int>(p.y() * 2) * 10 +
               static_cast<int>(p.z() * 2);
    };
    const double n = static_cast<double>(b.positions.size());
    for (const auto& w : a.positions) share_a[cell(w)] += 1.0 / n;
    for (const auto& w : b.positions) share_b[cell(w)] += 1.0 / n;
    for (const auto& [k, v] : share_b) EXPECT_NEAR(share_a[k], v, 0.01) << "cell " << k;
}

// Lazy decay changes only the rounding of the errors. A decision (winner, insertion point)
// flips only at a near-tie of two errors, which none of these runs meets: the networks then
// coincide but for the errors' last bits. Either way their statistics agree within 1%.
TEST(GngFast, LazyDecayAgreesWithEagerDecay) {
    const auto input = corner_scene(20000, 11);
    const GngConfig cfg = config(2000, 100);
    for (uint64_t seed : {1, 2}) {
        GngTrainer lazy(input, cfg, seed);
        NaiveGng eager(input, cfg, seed, /*lazy=*/false);
        size_t flips = 0;
        while (!lazy.done() && !eager.done()) {
            const GngStep a = lazy.step(), b = eager.step();
            flips += a.winner != b.winner || a.second != b.second || a.inserted != b.inserted;
        }
        const GngNetwork a = lazy.network(), b = eager.network();
        expect_same_statistics(input, a, b);
        RecordProperty("decision_flips_seed_" + std::to_string(seed), static_cast<int>(flips));
        if (flips > 0 || a.positions != b.positions) continue;
        for (size_t i = 0; i < a.errors.size(); ++i) {
            if (b.errors[i] > 1e-280) {
                EXPECT_NEAR(a.errors[i] / b.errors[i], 1.0, 1e-9) << i;
            }
        }
    }
}

TEST(GngFast, ReachesTheStopSizeWithValidEdges) {
    const auto input = corner_scene(10000, 4);
    const GngConfig cfg = config(1500, 60);
    const GngNetwork net = grow_gng(input, cfg, 3);
    ASSERT_EQ(net.positions.size(), 1500u);
    EXPECT_EQ(net.signals_used % 60, 0u);
    EXPECT_LT(net.signals_used, cfg.signal_limit());
    EXPECT_EQ(net.errors.size(), net.positions.size());
    std::set<std::pair<uint32_t, uint32_t>> seen;
    std::vector<int> degree(net.positions.size(), 0);
    for (const auto& [a, b] : net.edges) {
        ASSERT_LT(a, b);  // no self loops, canonical order
        ASSERT_LT(b, net.positions.size());
        EXPECT_TRUE(seen.insert({a, b}).second) << "duplicate edge";
        ++degree[a], ++degree[b];
    }
    EXPECT_TRUE(std::is_sorted(net.edges.begin(), net.edges.end()));
    for (int d : degree) EXPECT_GE(d, 1);
    for (double e : net.errors) EXPECT_TRUE(std::isfinite(e) && e >= 0.0);
}

TEST(GngFast, DeterministicBySeed) {
    const auto input = corner_scene(5000, 8);
    const GngConfig cfg = config(300, 30);
    const GngNetwork a = grow_gng(input, cfg, 21), b = grow_gng(input, cfg, 21);
    expect_same_network(a, b);
    EXPECT_FALSE(grow_gng(input, cfg, 22).positions == a.positions);
}

TEST(GngFast, NeuronsOfASphereLieOnIt) {
    const auto input = sphere(20000, 5);
    const GngNetwork net = grow_gng(input, config(1000, 100), 1);
    double off = 0.0;
    for (const auto& w : net.positions) off += std::abs(w.norm() - 1.f);
    EXPECT_LT(off / static_cast<double>(net.positions.size()), 0.01);
}

TEST(GngFast, StopsAtMaxSignalsWithASafetyCapByDefault) {
    const auto input = corner_scene(2000, 6);
    GngConfig cfg = config(500, 10);
    cfg.max_signals = 1234;
    EXPECT_EQ(grow_gng(input, cfg, 1).signals_used, 1234u);
    // Far more neurons than the 4 distinct inputs: the network cannot grow; the cap stops it.
    const std::vector<Vec3f> four = {Vec3f(0, 0, 0), Vec3f(1, 0, 0), Vec3f(0, 1, 0),
                                     Vec3f(0, 0, 1)};
    const GngConfig big = config(100, 10, 5);
    const GngNetwork net = grow_gng(four, big, 1);
    EXPECT_LE(net.signals_used, big.signal_limit());
    EXPECT_FALSE(net.positions.empty());
}

const MethodInfo& gng_method() { return *Registry::get().method("gng"); }

Cloud run_filter(const Cloud& in, const json& given, Context& ctx) {
    const MethodInfo& m = gng_method();
    return m.make_cloud_stage(resolve_params(m.params, given, "test"))->apply(in, ctx);
}

TEST(GngFilter, NeuronsCarryTheFieldsOfTheirNearestInputPoint) {
    Cloud in;
    in.points = corner_scene(3000, 9);
    for (size_t i = 0; i < in.size(); ++i) {
        in.normals.push_back(Vec3f::UnitZ());
        in.colors.push_back(Rgb8{static_cast<uint8_t>(i % 251), static_cast<uint8_t>(i / 251), 9});
        in.intensity.push_back(static_cast<float>(i));
    }
    Context ctx{17, 2};
    const Cloud out = run_filter(in, {{"neurons", 200}, {"lambda", 50}}, ctx);
    ASSERT_EQ(out.size(), 200u);
    ASSERT_NO_THROW(out.check("gng"));
    ASSERT_TRUE(out.has_normals() && out.has_colors() && out.has_intensity());
    EXPECT_EQ(ctx.counts.at("neurons"), 200.0);
    EXPECT_GE(ctx.counts.at("edges"), 199.0);
    EXPECT_EQ(std::fmod(ctx.counts.at("signals"), 50.0), 0.0);
    for (size_t k = 0; k < out.size(); ++k) {
        const auto src = static_cast<size_t>(out.intensity[k]);  // intensity = input index
        double best = INFINITY;
        for (const auto& p : in.points)
            best = std::min(best, (p - out.points[k]).cast<double>().norm());
        EXPECT_NEAR((in.points[src] - out.points[k]).cast<double>().norm(), best, 1e-6);
        EXPECT_TRUE(out.colors[k] == in.colors[src]);
    }
}

TEST(GngFilter, AtMostOneNeuronPerInputPoint) {
    Cloud in;
    in.points = corner_scene(50, 10);
    Context ctx{3, 1};
    EXPECT_EQ(run_filter(in, {{"neurons", 200}, {"lambda", 20}}, ctx).size(), 50u);
    EXPECT_EQ(ctx.counts.at("neurons"), 50.0);
}

TEST(GngFilter, RejectsEmptyInputAndBadParameters) {
    Context ctx{1, 1};
    try {
        run_filter(Cloud{}, json::object(), ctx);
        FAIL() << "no error for an empty cloud";
    } catch (const Error& e) {
        EXPECT_STREQ(e.what(), "gng: empty input cloud");
    }
    for (const json& bad : {json{{"neurons", 1}}, json{{"lambda", 0}}, json{{"beta", 1.0}},
                            json{{"eps_b", 1.5}}, json{{"max_age", 0}}})
        EXPECT_THROW(resolve_params(gng_method().params, bad, "test"), ManifestError) << bad;
    GngConfig cfg;
    cfg.alpha = -0.1;
    EXPECT_THROW(cfg.check(), Error);
    EXPECT_THROW(grow_gng({}, GngConfig{}, 1), Error);
}

}  // namespace
}  // namespace pcb
