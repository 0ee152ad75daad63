// How our kernels split work over threads: contiguous index ranges, one per thread, the first on
// the calling thread (parallel_ranges), or fixed chunks taken by the threads as they free up
// (parallel_chunks). Results must not depend on the split (each range writes its own
// outputs, reductions happen afterwards in a fixed order).
#pragma once

#include <algorithm>
#include <atomic>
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

/// Runs fn(lo, hi, chunk) for every chunk = 0 .. ceil(n / chunk_size) - 1 on
/// [chunk·chunk_size, min(n, (chunk+1)·chunk_size)), on max(1, threads) threads that take the
/// next chunk as they finish one (the calling thread among them): for work whose cost per item
/// varies, where one contiguous range per thread would leave a thread idle. Which thread runs a
/// chunk varies; the chunks do not, so results indexed by chunk do not depend on the threads.
/// fn must not throw.
template <class F>
void parallel_chunks(size_t n, int threads, size_t chunk_size, const F& fn) {
    chunk_size = std::max<size_t>(1, chunk_size);
    const size_t chunks = (n + chunk_size - 1) / chunk_size;
    std::atomic<size_t> next{0};
    auto worker = [&] {
        for (size_t c; (c = next.fetch_add(1, std::memory_order_relaxed)) < chunks;)
            fn(c * chunk_size, std::min(n, (c + 1) * chunk_size), c);
    };
    const size_t workers = std::min<size_t>(static_cast<size_t>(std::max(1, threads)), chunks);
    std::vector<std::thread> pool;
    for (size_t t = 1; t < workers; ++t) pool.emplace_back(worker);
    worker();
    for (auto& th : pool) th.join();
}

/// Threads worth starting for n items when each should get at least `min_items` (1 .. threads).
inline int threads_for(size_t n, int threads, size_t min_items) {
    return static_cast<int>(std::max<size_t>(
        1, std::min<size_t>(static_cast<size_t>(std::max(1, threads)), n / min_items + 1)));
}

}  // namespace pcb
