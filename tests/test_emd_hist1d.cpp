// emd_hist1d_argcn (docs/metrics.md "EMD": AR-GCN's pyemd emd_samples on the flattened coordinates)
// against an independent reference of pyemd.emd_samples written here: numpy 'auto' bins
// (histogram_bin_edges), numpy.histogram by searchsorted on the edges (numpy's path for an
// array of bins, which emd_samples passes), and the transport solved by the north-west corner
// rule over the sorted bins (optimal on a line) with the cost |centre_i - centre_j| -- a
// different method from the metric's CDF difference. Plus cases computed fully by hand.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <random>

#include "core/error.hpp"
#include "core/random.hpp"
#include "core/registry.hpp"

namespace pcb {
namespace {

double metric(const Cloud& p, const Cloud& g) {
    const MetricInfo* m = Registry::get().metric("emd_hist1d_argcn");
    if (!m) throw Error("emd_hist1d_argcn is not registered");
    MetricInput in;
    in.pred = &p, in.gt = &g;
    const auto v = m->compute(in, resolve_params(m->params, json::object(), "t"));
    EXPECT_EQ(v.size(), 1u);
    EXPECT_EQ(v.count("emd_hist1d_argcn"), 1u);
    return v.count("emd_hist1d_argcn") ? v.at("emd_hist1d_argcn") : NAN;
}

std::vector<double> flat(const Cloud& c) {  // x0 y0 z0 x1 y1 z1 ... as AR-GCN's reshape(-1)
    std::vector<double> v;
    for (const auto& q : c.points) v.insert(v.end(), {double(q.x()), double(q.y()), double(q.z())});
    return v;
}

// numpy.percentile, default method 'linear': virtual index q (n - 1), linear between neighbours.
double np_percentile(std::vector<double> x, double q) {
    std::sort(x.begin(), x.end());
    const double h = (static_cast<double>(x.size()) - 1) * q / 100;
    const size_t i = static_cast<size_t>(h);
    if (i + 1 >= x.size()) return x.back();
    return x[i] + (h - static_cast<double>(i)) * (x[i + 1] - x[i]);
}

struct Reference {
    std::vector<double> edges;
    bool sturges = false;  // which width 'auto' chose
    double value = 0;
};

// pyemd.emd_samples(first, second) with its defaults (bins='auto', normalized, euclidean).
Reference emd_samples(const std::vector<double>& a, const std::vector<double>& b) {
    Reference r;
    std::vector<double> all = a;
    all.insert(all.end(), b.begin(), b.end());
    const double lo = *std::min_element(all.begin(), all.end());
    const double hi = *std::max_element(all.begin(), all.end());
    if (lo == hi) return r;  // one bin holding everything: both histograms equal, cost 0
    const double n = static_cast<double>(all.size());
    const double sturges = (hi - lo) / (std::log2(n) + 1);
    const double fd = 2 * (np_percentile(all, 75) - np_percentile(all, 25)) * std::pow(n, -1. / 3);
    const double width = fd != 0 ? std::min(fd, sturges) : sturges;
    r.sturges = width == sturges;
    const auto bins = static_cast<size_t>(std::ceil((hi - lo) / width));
    for (size_t i = 0; i <= bins; ++i)  // numpy.linspace(lo, hi, bins + 1)
        r.edges.push_back(i == bins ? hi : lo + static_cast<double>(i) * ((hi - lo) / bins));
    // np.histogram(x, bins=edges): counts of [e_i, e_i+1), the last bin closed; normalised.
    auto hist = [&](const std::vector<double>& x) {
        std::vector<double> h(bins, 0);
        for (double v : x) {
            const auto k = std::upper_bound(r.edges.begin(), r.edges.end(), v) - r.edges.begin();
            h[std::min<size_t>(static_cast<size_t>(k) - 1, bins - 1)] += 1.0 / x.size();
        }
        return h;
    };
    std::vector<double> s = hist(a), d = hist(b);
    // North-west corner transport between the bin centres, left to right.
    size_t i = 0, j = 0;
    while (i < bins && j < bins) {
        const double move = std::min(s[i], d[j]);
        const double ci = (r.edges[i] + r.edges[i + 1]) / 2, cj = (r.edges[j] + r.edges[j + 1]) / 2;
        r.value += move * std::fabs(ci - cj);
        s[i] -= move, d[j] -= move;
        if (s[i] <= 1e-15) ++i;
        if (d[j] <= 1e-15) ++j;
    }
    return r;
}

Cloud cloud(const std::vector<std::array<float, 3>>& pts) {
    Cloud c;
    for (const auto& q : pts) c.points.emplace_back(q[0], q[1], q[2]);
    return c;
}

Cloud random_cloud(size_t n, uint64_t seed, bool gaussian) {
    std::mt19937_64 rng(seed);
    Cloud c;
    for (size_t i = 0; i < n; ++i) {
        auto draw = [&] { return static_cast<float>(gaussian ? normal01(rng) : uniform01(rng)); };
        const float x = draw(), y = draw(), z = draw();
        c.points.emplace_back(x, y, z);
    }
    return c;
}

// The reference itself on the 1-D samples [1,2,3,4] and [2,3,4,5]: concat sorted
// 1,2,2,3,3,4,4,5 (n = 8, range 4); p25 at index 1.75 -> 2, p75 at 5.25 -> 4, IQR 2;
// FD = 2*2*8^(-1/3) = 2, Sturges = 4/(3+1) = 1 -> width 1, 4 bins, edges 1,2,3,4,5.
// first -> [1,1,1,1]/4, second -> [0,1,1,2]/4 (5 in the closed last bin); CDF differences
// 1/4, 1/4, 1/4 -> 0.75 (the true 1-D EMD of the samples is 1).
TEST(EmdHist1dReference, HandCaseOfTheBrief) {
    const Reference r = emd_samples({1, 2, 3, 4}, {2, 3, 4, 5});
    EXPECT_EQ(r.edges, (std::vector<double>{1, 2, 3, 4, 5}));
    EXPECT_TRUE(r.sturges);
    EXPECT_NEAR(r.value, 0.75, 1e-12);
}

TEST(EmdHist1d, IdenticalSetsGiveZero) {
    const Cloud a = random_cloud(500, 1, true);
    EXPECT_EQ(metric(a, a), 0.0);
    const Cloud one = cloud({{2, 2, 2}});  // every coordinate equal: range 0
    EXPECT_EQ(metric(one, one), 0.0);
}

// P = (1,2,3), (4,5,6) -> [1..6]; G = (2,3,4), (5,6,7) -> [2..7]. Concat sorted
// 1,2,2,3,3,4,4,5,5,6,6,7 (n = 12, range 6): p25 at 2.75 -> 2.75, p75 at 8.25 -> 5.25, IQR 2.5,
// FD = 5 * 12^(-1/3) = 2.184, Sturges = 6 / (log2 12 + 1) = 1.309 -> 5 bins of 1.2, edges
// 1, 2.2, 3.4, 4.6, 5.8, 7. P -> [2,1,1,1,1]/6, G -> [1,1,1,1,2]/6: the CDF difference is 1/6
// after each of the first four bins -> 4 * 1/6 * 1.2 = 0.8.
TEST(EmdHist1d, FlattenedCoordinatesByHand) {
    const Cloud p = cloud({{1, 2, 3}, {4, 5, 6}}), g = cloud({{2, 3, 4}, {5, 6, 7}});
    EXPECT_NEAR(metric(p, g), 0.8, 1e-12);
    EXPECT_NEAR(metric(g, p), 0.8, 1e-12);
    EXPECT_NEAR(emd_samples(flat(p), flat(g)).value, 0.8, 1e-12);
}

// P = origin, G = (1,1,1): concat 0,0,0,1,1,1; p25 at 1.25 -> 0, p75 at 3.75 -> 1, FD =
// 2 * 6^(-1/3) = 1.10, Sturges = 1 / (log2 6 + 1) = 0.279 -> ceil(3.585) = 4 bins; all of P in
// bin 0, all of G in bin 3: 3 bin widths = 0.75.
TEST(EmdHist1d, TwoPointsByHand) {
    EXPECT_NEAR(metric(cloud({{0, 0, 0}}), cloud({{1, 1, 1}})), 0.75, 1e-12);
}

// IQR = 0 -> Sturges alone. P = 10 x origin; G = 10 x origin + (1,1,1): 60 zeros and 3 ones
// (n = 63), both quartiles 0; width = 1 / (log2 63 + 1) -> ceil(6.977) = 7 bins. P all in bin
// 0; G 30/33 in bin 0 and 3/33 in bin 6: (3/33) * 6 * (1/7) = 6/77.
TEST(EmdHist1d, ZeroIqrFallsBackToSturges) {
    Cloud p = cloud(std::vector<std::array<float, 3>>(10, {0, 0, 0})), g = p;
    g.points.emplace_back(1, 1, 1);
    EXPECT_NEAR(metric(p, g), 6.0 / 77, 1e-12);
    const Reference r = emd_samples(flat(p), flat(g));
    EXPECT_TRUE(r.sturges);
    EXPECT_EQ(r.edges.size(), 8u);
    EXPECT_NEAR(r.value, 6.0 / 77, 1e-12);
}

// P = G + s on every coordinate: the flattened sample shifts by s; bins resolve it to within
// one bin width (the true 1-D EMD is s).
TEST(EmdHist1d, ShiftIsResolvedToABinWidth) {
    const Cloud g = random_cloud(2000, 7, false);
    for (const float s : {0.05f, 0.25f, 1.0f}) {
        Cloud p = g;
        for (auto& q : p.points) q.array() += s;
        const Reference r = emd_samples(flat(p), flat(g));
        const double v = metric(p, g);
        EXPECT_NEAR(v, r.value, 1e-9) << s;
        EXPECT_NEAR(v, s, r.edges[1] - r.edges[0]) << s;
    }
}

// Random clouds of different sizes, both width rules, against the reference.
TEST(EmdHist1d, MatchesIndependentEmdSamples) {
    int fd_cases = 0, sturges_cases = 0;
    for (uint64_t seed = 0; seed < 12; ++seed) {
        const size_t np = seed % 3 == 0 ? 3 + seed : 200 + 37 * seed, ng = np / 2 + 5;
        const Cloud p = random_cloud(np, 100 + seed, seed % 2 == 0);
        Cloud g = random_cloud(ng, 200 + seed, seed % 4 < 2);
        for (auto& q : g.points) q *= 1.0f + 0.1f * seed;
        const Reference r = emd_samples(flat(p), flat(g));
        (r.sturges ? sturges_cases : fd_cases) += 1;
        EXPECT_NEAR(metric(p, g), r.value, 1e-9 + 1e-9 * r.value) << "seed " << seed;
        EXPECT_NEAR(metric(g, p), r.value, 1e-9 + 1e-9 * r.value) << "seed " << seed;
    }
    EXPECT_GT(fd_cases, 0);
    EXPECT_GT(sturges_cases, 0);
}

// Integer coordinates: many samples fall exactly on bin edges (half-open bins, closed last).
TEST(EmdHist1d, ValuesOnBinEdgesMatchNumpyBinning) {
    for (uint64_t seed = 0; seed < 6; ++seed) {
        std::mt19937_64 rng(seed);
        Cloud p, g;
        for (int i = 0; i < 40; ++i) {
            auto d = [&](int k) { return static_cast<float>(uniform_index(rng, k)); };
            p.points.emplace_back(d(9), d(9), d(9));
            g.points.emplace_back(d(7), d(9), d(5));
        }
        EXPECT_NEAR(metric(p, g), emd_samples(flat(p), flat(g)).value, 1e-9) << seed;
    }
}

// Golden value from numpy 1.24.2 (histogram_bin_edges 'auto' -> 9 bins, np.histogram) with the
// transport by scipy.stats.wasserstein_distance between the bin centres (0.23256172839506167)
// and by the CDF formula (0.23256172839506173): P coordinates ((7i) mod 23) / 8, i < 90; G
// coordinates ((5i + 3) mod 19) / 8 + 0.5, i < 60 (dyadic, exact in float).
TEST(EmdHist1d, GoldenFromNumpy) {
    Cloud p, g;
    auto pv = [](int i) { return static_cast<float>((7 * i) % 23) / 8; };
    auto gv = [](int i) { return static_cast<float>((5 * i + 3) % 19) / 8 + 0.5f; };
    for (int k = 0; k < 30; ++k) p.points.emplace_back(pv(3 * k), pv(3 * k + 1), pv(3 * k + 2));
    for (int k = 0; k < 20; ++k) g.points.emplace_back(gv(3 * k), gv(3 * k + 1), gv(3 * k + 2));
    EXPECT_NEAR(metric(p, g), 0.23256172839506173, 1e-12);
    const Reference r = emd_samples(flat(p), flat(g));
    EXPECT_EQ(r.edges.size(), 10u);
    EXPECT_NEAR(r.value, 0.23256172839506173, 1e-12);
}

TEST(EmdHist1dErrors, EmptyOrMissingSetsThrow) {
    const MetricInfo* m = Registry::get().metric("emd_hist1d_argcn");
    ASSERT_NE(m, nullptr);
    const Params none = resolve_params(m->params, json::object(), "t");
    const Cloud a = cloud({{0, 0, 0}}), empty;
    MetricInput in;
    in.pred = &a;
    EXPECT_THROW(m->compute(in, none), Error);  // no G
    in.gt = &empty;
    EXPECT_THROW(m->compute(in, none), Error);
    in.gt = &a, in.pred = &empty;
    EXPECT_THROW(m->compute(in, none), Error);
}

}  // namespace
}  // namespace pcb
