// core/parallel.hpp: parallel_chunks visits every index exactly once, in fixed chunks whatever
// the thread count, and parallel_ranges splits as documented.
#include <gtest/gtest.h>

#include <atomic>
#include <vector>

#include "core/parallel.hpp"

namespace pcb {
namespace {

TEST(Parallel, ChunksCoverEveryIndexOnceInFixedChunks) {
    for (const size_t n :
         {size_t{0}, size_t{1}, size_t{511}, size_t{512}, size_t{513}, size_t{5000}}) {
        for (const int threads : {1, 2, 3, 8}) {
            SCOPED_TRACE(testing::Message() << "n " << n << ", threads " << threads);
            std::vector<std::atomic<int>> seen(n);
            const size_t chunks = (n + 511) / 512;
            std::vector<std::pair<size_t, size_t>> bounds(chunks, {1, 0});
            std::atomic<size_t> calls{0};
            parallel_chunks(n, threads, 512, [&](size_t lo, size_t hi, size_t c) {
                ++calls;
                ASSERT_LT(c, chunks);
                bounds[c] = {lo, hi};
                for (size_t i = lo; i < hi; ++i) ++seen[i];
            });
            EXPECT_EQ(calls.load(), chunks);
            for (size_t i = 0; i < n; ++i) EXPECT_EQ(seen[i].load(), 1) << i;
            for (size_t c = 0; c < chunks; ++c) {
                EXPECT_EQ(bounds[c].first, c * 512);
                EXPECT_EQ(bounds[c].second, std::min(n, (c + 1) * 512));
            }
        }
    }
}

TEST(Parallel, RangesSplitContiguouslyOnePerThread) {
    std::vector<std::pair<size_t, size_t>> got(3);
    parallel_ranges(10, 3, [&](size_t lo, size_t hi, size_t part) { got[part] = {lo, hi}; });
    EXPECT_EQ(got, (std::vector<std::pair<size_t, size_t>>{{0, 3}, {3, 6}, {6, 10}}));
}

}  // namespace
}  // namespace pcb
