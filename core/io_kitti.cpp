// KITTI velodyne scans: a headerless sequence of float32 little-endian records
// (x, y, z, reflectance), 16 bytes each. Reflectance is stored as Cloud::intensity.
#include <algorithm>
#include <cstring>

#include "core/fs.hpp"
#include "core/io.hpp"
#include "core/io_detail.hpp"

namespace pcb {
namespace {

using namespace io_detail;

constexpr size_t kRecord = 16;

float load_le(const char* p, bool swap) {
    char b[4];
    std::memcpy(b, p, 4);
    if (swap) std::reverse(b, b + 4);
    float v;
    std::memcpy(&v, b, 4);
    return v;
}

void store_le(std::string& out, float v, bool swap) {
    char b[4];
    std::memcpy(b, &v, 4);
    if (swap) std::reverse(b, b + 4);
    out.append(b, 4);
}

}  // namespace

Cloud read_kitti_bin(const std::string& path, const ReadOptions& options) {
    const std::string data = slurp(path);
    if (const size_t tail = data.size() % kRecord; tail != 0)
        throw byte_error(path, data.size() - tail,
                         "trailing partial record of " + std::to_string(tail) +
                             " bytes (KITTI .bin size must be a multiple of 16, got " +
                             std::to_string(data.size()) + ")");
    const bool swap = !host_is_little_endian();
    const size_t n = data.size() / kRecord;
    PointPolicy policy(path, options);
    Cloud cloud;
    cloud.points.reserve(n);
    cloud.intensity.reserve(n);
    for (size_t i = 0; i < n; ++i) {
        const char* rec = data.data() + i * kRecord;
        const Vec3f p(load_le(rec, swap), load_le(rec + 4, swap), load_le(rec + 8, swap));
        if (!policy.keep(p, [i] { return "byte " + std::to_string(i * kRecord); })) continue;
        cloud.points.push_back(p);
        cloud.intensity.push_back(load_le(rec + 12, swap));
    }
    policy.finish(cloud);
    return cloud;
}

void write_kitti_bin(const std::string& path, const Cloud& cloud) {
    cloud.check(path);
    const bool swap = !host_is_little_endian();
    atomic_write(
        path,
        [&](std::ostream& out) {
            BlockWriter w(out);
            for (size_t i = 0; i < cloud.size(); ++i) {
                for (int k = 0; k < 3; ++k) store_le(w.buf(), cloud.points[i][k], swap);
                store_le(w.buf(), cloud.has_intensity() ? cloud.intensity[i] : 0.0f, swap);
                w.maybe_flush();
            }
            w.flush();
        },
        /*binary=*/true);
}

}  // namespace pcb
