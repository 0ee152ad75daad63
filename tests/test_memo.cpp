// core/memo.hpp: one make() per key however many threads ask, the least recently used value
// dropped past the capacity, failures not kept, values that outlive their eviction.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "core/memo.hpp"

namespace pcb {
namespace {

TEST(Memo, MakesOnceForConcurrentAskers) {
    Memo<std::string, int> memo(4);
    std::atomic<int> calls{0};
    std::vector<std::thread> threads;
    std::vector<int> got(8, 0);
    for (int t = 0; t < 8; ++t)
        threads.emplace_back([&, t] {
            got[t] = *memo.get("k", [&] {
                ++calls;
                std::this_thread::sleep_for(std::chrono::milliseconds(50));
                return 42;
            });
        });
    for (auto& th : threads) th.join();
    EXPECT_EQ(calls.load(), 1);
    EXPECT_EQ(memo.made(), 1u);
    for (int v : got) EXPECT_EQ(v, 42);
}

TEST(Memo, DropsTheLeastRecentlyUsedPastItsCapacity) {
    Memo<int, int> memo(2);
    int calls = 0;
    auto make = [&](int v) { return [&calls, v] { return ++calls, v * 10; }; };
    EXPECT_EQ(*memo.get(1, make(1)), 10);
    EXPECT_EQ(*memo.get(2, make(2)), 20);
    EXPECT_EQ(*memo.get(1, make(1)), 10);  // kept; 1 is now the most recent
    EXPECT_EQ(calls, 2);
    const auto two = memo.get(2, make(2));  // kept; 2 most recent, 1 least
    EXPECT_EQ(*memo.get(3, make(3)), 30);   // drops 1
    EXPECT_EQ(calls, 3);
    EXPECT_EQ(*memo.get(2, make(2)), 20);  // still kept
    EXPECT_EQ(calls, 3);
    EXPECT_EQ(*memo.get(1, make(1)), 10);  // made again
    EXPECT_EQ(calls, 4);
    EXPECT_EQ(*two, 20);  // a dropped value lives on while held
}

TEST(Memo, AFailureReachesTheAskerAndIsNotKept) {
    Memo<std::string, int> memo(4);
    EXPECT_THROW(memo.get("k", []() -> int { throw std::runtime_error("no"); }),
                 std::runtime_error);
    EXPECT_EQ(*memo.get("k", [] { return 7; }), 7);
    EXPECT_EQ(memo.made(), 2u);
}

TEST(Memo, SharedValuesAreKeptWhereTheyWereBuilt) {
    Memo<std::string, std::vector<int>> memo(1);
    const int* data = nullptr;
    const auto a = memo.get_shared("k", [&] {
        auto v = std::make_shared<const std::vector<int>>(std::vector<int>{1, 2, 3});
        data = v->data();
        return v;
    });
    const auto b = memo.get_shared("k", [] { return std::make_shared<const std::vector<int>>(); });
    EXPECT_EQ(a.get(), b.get());
    EXPECT_EQ(b->data(), data);
}

}  // namespace
}  // namespace pcb
