// The one way our kernels split work over threads: contiguous index ranges, one per thread, the
// first on the calling thread. Results must not depend on the split (each range writes its own
// outputs, reductions happen afterwards in a fixed order).
#pragma once

#include <algorithm>
#include <cstddef>
#include <thread>
#include <vector>

namespace pcb {

/// Runs fn(lo, hi, part) for part = 0 .. parts-1 on [n·part/parts, n·(part+1)/parts), parts =
/// max(1, threads); part 0 on the calling thread. fn must not throw.
template <class F>
void parallel_ranges(size_t n, int threads, const F& fn) {
    const size_t parts = static_cast<size_t>(std::max(1, threads));
    if (parts == 1) return fn(size_t{0}, n, size_t{0});
    std::vector<std::thread> pool;
    pool.reserve(parts - 1);
    for (size_t t = 1; t < parts; ++t) pool.emplace_back(fn, n * t / parts, n * (t + 1) / parts, t);
    fn(size_t{0}, n / parts, size_t{0});
    for (auto& th : pool) th.join();
}

/// Threads worth starting for n items when each should get at least `min_items` (1 .. threads).
inline int threads_for(size_t n, int threads, size_t min_items) {
    return static_cast<int>(std::max<size_t>(
        1, std::min<size_t>(static_cast<size_t>(std::max(1, threads)), n / min_items + 1)));
}

}  // namespace pcb
