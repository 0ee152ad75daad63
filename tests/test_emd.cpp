// EMD: the auction against the exact Hungarian twin on small sets, the certified gap on larger
// ones, and exact synthetic cases.
#include <gtest/gtest.h>

#include "core/error.hpp"
#include "core/random.hpp"
#include "metrics/emd.hpp"
#include "tests/hungarian.hpp"

namespace pcb {
namespace {

std::vector<Vec3f> random_points(size_t n, uint64_t seed, float spread = 1.f) {
    std::mt19937_64 rng(seed);
    std::vector<Vec3f> pts(n);
    for (auto& p : pts)
        p = spread * Vec3f(static_cast<float>(uniform01(rng)), static_cast<float>(uniform01(rng)),
                           static_cast<float>(uniform01(rng)));
    return pts;
}

class EmdSizes : public ::testing::TestWithParam<size_t> {};

TEST_P(EmdSizes, MatchesExactHungarian) {
    const size_t n = GetParam();
    for (uint64_t seed : {1, 2, 3}) {
        const auto p = random_points(n, seed), g = random_points(n, seed + 100);
        const double exact = test::exact_emd(p, g);
        const EmdResult r = emd_auction(p, g, 1e-6);
        EXPECT_GE(r.emd, exact - 1e-12);
        EXPECT_LE(r.emd - exact, r.gap + 1e-12) << "gap bound violated";
        EXPECT_LE(r.gap, 1e-6 * r.emd + 1e-15);
        EXPECT_NEAR(r.emd, exact, 2e-6 * exact);
        // A bijection.
        std::vector<int> seen(n, 0);
        for (int32_t j : r.assignment) ++seen.at(j);
        for (int s : seen) EXPECT_EQ(s, 1);
    }
}

INSTANTIATE_TEST_SUITE_P(Sizes, EmdSizes, ::testing::Values(1, 2, 5, 31, 100, 300));

TEST(Emd, ShiftedSetGivesTheShift) {
    // Points far apart relative to the shift: the identity matching is optimal, EMD = |t|.
    std::vector<Vec3f> p, g;
    for (int i = 0; i < 50; ++i) {
        p.emplace_back(static_cast<float>(i), static_cast<float>(i * i % 7), 0.f);
        g.push_back(p.back() + Vec3f(0.01f, 0.02f, -0.02f));
    }
    double shift = 0;  // |t| as the float coordinates hold it
    for (size_t i = 0; i < p.size(); ++i) shift += (g[i] - p[i]).cast<double>().norm() / 50.0;
    EXPECT_NEAR(shift, 0.03, 1e-5);
    const EmdResult r = emd_auction(p, g, 1e-6);
    EXPECT_NEAR(r.emd, shift, 1e-12);
    EXPECT_EQ(emd_auction(p, p, 1e-6).emd, 0.0);
}

TEST(Emd, DifferentSizesAndEmptySetsAreErrors) {
    EXPECT_THROW(emd_auction(random_points(5, 1), random_points(6, 2)), Error);
    EXPECT_THROW(emd_auction({}, {}), Error);
}

TEST(Emd, GapHonouredOnLargerSets) {
    const auto p = random_points(1500, 7), g = random_points(1500, 8);
    const EmdResult r = emd_auction(p, g, 1e-6);
    EXPECT_LE(r.gap, 1e-6 * r.emd);
    EXPECT_NEAR(r.emd, test::exact_emd(p, g), r.gap + 1e-12);
}

}  // namespace
}  // namespace pcb
