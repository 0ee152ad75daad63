// Helpers shared by the benchmarks: cached area-uniform samples of CGAL's bunny00, the raw
// 640x480 room_scan view, the process CPU time. Header-only.
#pragma once

#include <sys/resource.h>

#include <algorithm>
#include <cstdint>
#include <map>
#include <random>
#include <utility>
#include <vector>

#include "core/registry.hpp"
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

/// The finite points of the raw 640x480 room_scan view 0 (~300k points), made once.
inline const Cloud& raw_room_view() {
    static const Cloud c = [] {
        const DatasetInfo& room = *Registry::get().dataset("room_scan");
        const Params p = resolve_params(room.params, {{"image_scale", 1.0}}, "bench");
        const Cloud v = room.make(p, room.items(p).front(), 1).input;
        Cloud f = v.empty_like();
        for (size_t i = 0; i < v.size(); ++i)
            if (v.points[i].allFinite()) f.push_from(v, i);
        return f;
    }();
    return c;
}

/// `n` keypoints at the points of `c` (from index `first` on) with a finite position and a
/// non-zero finite normal, drawn with `seed` (source index = the point; response 0).
inline Keypoints random_surface_keypoints(const Cloud& c, size_t n, uint64_t seed,
                                          size_t first = 0) {
    std::vector<size_t> ok;
    for (size_t i = first; i < c.size(); ++i)
        if (c.points[i].allFinite() && c.normals[i].allFinite() && c.normals[i].norm() > 0)
            ok.push_back(i);
    std::mt19937_64 rng(seed);
    std::shuffle(ok.begin(), ok.end(), rng);
    Keypoints kp;
    for (size_t k = 0; k < n && k < ok.size(); ++k) {
        kp.points.push_back(c.points[ok[k]]);
        kp.source_index.push_back(static_cast<int64_t>(ok[k]));
        kp.response.push_back(0.0f);
    }
    return kp;
}

/// The CPU time of the process so far (all threads), in seconds: reported beside the wall time,
/// since the machine may be shared.
inline double cpu_seconds() {
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
           1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

}  // namespace pcb::bench
