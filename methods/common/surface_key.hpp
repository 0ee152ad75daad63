// The memo key of a surface (points + normals, bit for bit) at one radius: the kernels' shared
// per-surface tables (fpfh's SPFHs, harris3d's normal covariances) are kept under it, so every
// run that works on one view at one radius computes them once.
#pragma once

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "core/types.hpp"

namespace pcb {

/// 128 bits over the bytes of the surface (two multiply-rotate lanes over 64-bit words), the
/// count and the radius. Not cryptographic; the inputs are not adversarial.
inline std::string surface_key(const std::vector<Vec3f>& pts, const std::vector<Vec3f>& nrm,
                               double r) {
    uint64_t h1 = 0x9e3779b97f4a7c15ull, h2 = 0xc2b2ae3d27d4eb4full;
    auto mix = [&](const void* data, size_t bytes) {
        const auto* p = static_cast<const unsigned char*>(data);
        size_t i = 0;
        for (; i + 8 <= bytes; i += 8) {
            uint64_t w;
            std::memcpy(&w, p + i, 8);
            h1 = (h1 ^ w) * 0x87c37b91114253d5ull;
            h1 = (h1 << 31) | (h1 >> 33);
            h2 = (h2 + w) * 0x4cf5ad432745937full;
            h2 ^= h2 >> 29;
        }
        for (; i < bytes; ++i) h1 = (h1 ^ p[i]) * 0x100000001b3ull, h2 = (h2 + p[i]) * 31;
    };
    const uint64_t n = pts.size();
    mix(&n, sizeof n);
    mix(&r, sizeof r);
    mix(pts.data(), pts.size() * sizeof(Vec3f));
    mix(nrm.data(), nrm.size() * sizeof(Vec3f));
    return std::to_string(h1) + ":" + std::to_string(h2) + ":" + std::to_string(n);
}

}  // namespace pcb
