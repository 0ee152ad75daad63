// Brute-force farthest point sampling: the independent reference of core/fps and of the stages
// that use it (the fps filter, the upsamplers' output-size protocol). Header-only.
#pragma once

#include <algorithm>
#include <cstddef>
#include <limits>
#include <vector>

#include "core/types.hpp"

namespace pcb::test {

// Brute force: every step recomputes each unpicked point's distance to the picked set.
inline std::vector<size_t> fps_brute(const std::vector<Vec3f>& p, size_t n, size_t start) {
    std::vector<size_t> out{start};
    std::vector<char> picked(p.size(), 0);
    picked[start] = 1;
    while (out.size() < n) {
        double best = -1;
        size_t arg = 0;
        for (size_t i = 0; i < p.size(); ++i) {
            if (picked[i]) continue;
            double d = std::numeric_limits<double>::infinity();
            for (size_t j : out) {
                const double dx = double(p[i].x()) - p[j].x(), dy = double(p[i].y()) - p[j].y(),
                             dz = double(p[i].z()) - p[j].z();
                d = std::min(d, dx * dx + dy * dy + dz * dz);
            }
            if (d > best) best = d, arg = i;
        }
        picked[arg] = 1;
        out.push_back(arg);
    }
    return out;
}

}  // namespace pcb::test
