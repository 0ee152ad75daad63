// The fast GNG's parts against brute-force models (kernels/gng/gng_heap.hpp, gng_cells.hpp,
// gng_links.hpp): random operations, and after each one the state a linear model holds.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <utility>
#include <vector>

#include "core/random.hpp"
#include "kernels/gng/gng.hpp"
#include "kernels/gng/gng_cells.hpp"
#include "kernels/gng/gng_heap.hpp"
#include "kernels/gng/gng_links.hpp"
#include "kernels/gng/gng_modulo.hpp"

namespace pcb {
namespace {

TEST(GngHeap, TopIsTheLinearArgmaxUnderRandomOperations) {
    gng_detail::MaxErrorHeap heap;
    std::vector<double> key;  // by id, ids dense like the network's
    std::mt19937_64 rng(3);
    for (int op = 0; op < 20000; ++op) {
        const uint64_t kind = uniform_index(rng, 5);
        const double v = static_cast<double>(uniform_index(rng, 8));  // small values: ties
        if (key.size() < 2 || kind == 0) {
            heap.push(static_cast<uint32_t>(key.size()), v);
            key.push_back(v);
        } else if (kind == 1) {
            const auto id = static_cast<uint32_t>(uniform_index(rng, key.size()));
            heap.add(id, v);
            key[id] += v;
        } else if (kind == 2) {
            const auto id = static_cast<uint32_t>(uniform_index(rng, key.size()));
            heap.multiply(id, 0.5);
            key[id] *= 0.5;
        } else if (kind == 3) {  // remove id k: the last id takes its place
            const auto k = static_cast<uint32_t>(uniform_index(rng, key.size()));
            const auto last = static_cast<uint32_t>(key.size() - 1);
            heap.remove(k);
            if (k != last) heap.rename(last, k), key[k] = key[last];
            key.pop_back();
        } else {
            heap.scale_all(0x1p-3);
            for (double& k : key) k *= 0x1p-3;
        }
        const auto want = std::max_element(key.begin(), key.end()) - key.begin();  // first max
        ASSERT_EQ(heap.top(), static_cast<uint32_t>(want)) << "op " << op;
    }
}

TEST(GngCells, MatchTheirModelUnderRandomOperations) {
    gng_detail::CellLists lists;
    lists.reset(3);                                 // few cells: blocks chain (8 lanes each)
    std::vector<std::pair<uint32_t, Vec3f>> model;  // by id: cell, position
    std::mt19937_64 rng(4);
    auto point = [&] { return Vec3f(static_cast<float>(uniform01(rng)), 0.f, 1.f); };
    for (int op = 0; op < 5000; ++op) {
        const uint64_t kind = uniform_index(rng, 4);
        const auto n = static_cast<uint32_t>(model.size());
        if (n < 2 || kind == 0) {
            const auto cell = static_cast<uint32_t>(uniform_index(rng, 3));
            model.push_back({cell, point()});
            lists.add(n, cell, model.back().second);
        } else if (kind == 1) {  // move to another cell
            const auto id = static_cast<uint32_t>(uniform_index(rng, n));
            model[id] = {static_cast<uint32_t>(uniform_index(rng, 3)), point()};
            lists.remove(id);
            lists.add(id, model[id].first, model[id].second);
        } else if (kind == 2) {
            const auto id = static_cast<uint32_t>(uniform_index(rng, n));
            model[id].second = point();
            lists.set_position(id, model[id].second);
        } else {  // remove id k; the last id takes its place
            const auto k = static_cast<uint32_t>(uniform_index(rng, n));
            lists.remove(k);
            if (k != n - 1) lists.rename(n - 1, k), model[k] = model[n - 1];
            model.pop_back();
        }
        std::vector<std::pair<uint32_t, Vec3f>> seen(model.size());
        size_t count = 0;
        for (uint32_t cell = 0; cell < 3; ++cell)
            lists.for_each_block(cell, [&](const gng_detail::CellLists::Block& b, uint32_t lanes) {
                for (uint32_t l = 0; l < lanes; ++l, ++count) {
                    ASSERT_LT(b.id[l], seen.size());
                    seen[b.id[l]] = {cell, Vec3f(b.x[l], b.y[l], b.z[l])};
                }
            });
        ASSERT_EQ(count, model.size()) << "op " << op;
        ASSERT_TRUE(seen == model) << "op " << op;
    }
}

TEST(GngLinks, GrowBeyondTheInlineCapacityAndErase) {
    gng_detail::LinkList links;
    for (uint32_t i = 0; i < 40; ++i) links.push_back({i, 100 + i});
    ASSERT_EQ(links.size(), 40u);
    for (uint32_t i = 0; i < 40; ++i) EXPECT_EQ(links[i].edge, 100 + links[i].nb);
    links.erase_at(0);  // the last takes its place
    EXPECT_EQ(links[0].nb, 39u);
    gng_detail::LinkList moved = std::move(links);
    EXPECT_EQ(moved.size(), 39u);
    while (!moved.empty()) moved.erase_at(moved.size() - 1);
}

// x % d without a division, for divisors of every shape (powers of two, 2^k +- 1, large, input
// sizes) and dividends at the edges and at random.
TEST(GngModulo, EqualsTheRemainderOperator) {
    std::mt19937_64 rng(8);
    std::vector<uint64_t> divisors = {1,
                                      2,
                                      3,
                                      5,
                                      7,
                                      10,
                                      304496,
                                      (1u << 20),
                                      (1u << 20) + 1,
                                      UINT32_MAX,
                                      1ull << 32,
                                      (1ull << 32) + 1,
                                      1ull << 63,
                                      (1ull << 63) + 1,
                                      UINT64_MAX - 1,
                                      UINT64_MAX};
    for (int i = 0; i < 200; ++i) divisors.push_back(rng() >> uniform_index(rng, 64) | 1u);
    for (uint64_t d : divisors) {
        const gng_detail::ExactModulo mod(d);
        std::vector<uint64_t> xs = {0,
                                    1,
                                    d - 1,
                                    d,
                                    d + 1,
                                    2 * d - 1,
                                    UINT64_MAX,
                                    UINT64_MAX - 1,
                                    UINT64_MAX / d * d,
                                    UINT64_MAX / d * d - 1};
        for (int k = 0; k < 2000; ++k) xs.push_back(rng());
        for (uint64_t x : xs) ASSERT_EQ(mod(x), x % d) << x << " % " << d;
    }
}

// The step formulas by hand values (exact in float): w + eps (x - w), (a + b) / 2, |a - b|^2.
TEST(GngParts, StepArithmeticByHand) {
    EXPECT_EQ(gng_detail::move_toward(Vec3f(0, 0, 0), Vec3f(1, 2, 4), 0.25f),
              Vec3f(0.25f, 0.5f, 1.f));
    EXPECT_EQ(gng_detail::move_toward(Vec3f(2, 2, 2), Vec3f(0, 4, 2), 0.5f), Vec3f(1, 3, 2));
    EXPECT_EQ(gng_detail::midpoint(Vec3f(1, 2, 3), Vec3f(3, 4, 7)), Vec3f(2, 3, 5));
    EXPECT_EQ(gng_detail::sq_dist(Vec3f(1, 2, 3), Vec3f(4, 6, 3)), 25.f);
}

}  // namespace
}  // namespace pcb
