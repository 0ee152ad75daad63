// Helpers shared by the benchmarks: cached area-uniform samples of CGAL's bunny00. Header-only.
#pragma once

#include <cstdint>
#include <map>
#include <random>
#include <utility>

#include "datasets/catalogue.hpp"
#include "datasets/sampling.hpp"

namespace pcb::bench {

/// `n` area-uniform samples of bunny00 drawn with `seed`, computed once per (n, seed).
inline const Cloud& sample(size_t n, uint64_t seed) {
    static std::map<std::pair<size_t, uint64_t>, Cloud> cache;
    auto& c = cache[{n, seed}];
    if (c.empty()) {
        std::mt19937_64 rng(seed);
        c = sample_surface_uniform(*catalogue_mesh("bunny00"), n, rng, false);
    }
    return c;
}

}  // namespace pcb::bench
