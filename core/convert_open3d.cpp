#include "core/convert_open3d.hpp"

#include <algorithm>
#include <cmath>

namespace pcb {

open3d::geometry::PointCloud to_open3d(const Cloud& cloud) {
    open3d::geometry::PointCloud pc;
    pc.points_.reserve(cloud.size());
    for (const auto& p : cloud.points) pc.points_.push_back(p.cast<double>());
    if (cloud.has_normals()) {
        pc.normals_.reserve(cloud.size());
        for (const auto& n : cloud.normals) pc.normals_.push_back(n.cast<double>());
    }
    if (cloud.has_colors()) {
        pc.colors_.reserve(cloud.size());
        for (const auto& c : cloud.colors)
            pc.colors_.emplace_back(c.r / 255.0, c.g / 255.0, c.b / 255.0);
    }
    return pc;
}

namespace {
uint8_t to_byte(double v) {
    return static_cast<uint8_t>(std::lround(std::clamp(v, 0.0, 1.0) * 255.0));
}
}  // namespace

Cloud from_open3d(const open3d::geometry::PointCloud& pc, const Cloud& like) {
    Cloud out;
    out.points.reserve(pc.points_.size());
    for (const auto& p : pc.points_) out.points.push_back(p.cast<float>());
    if (like.has_normals() && pc.HasNormals())
        for (const auto& n : pc.normals_) out.normals.push_back(n.cast<float>());
    if (like.has_colors() && pc.HasColors())
        for (const auto& c : pc.colors_)
            out.colors.push_back(Rgb8{to_byte(c.x()), to_byte(c.y()), to_byte(c.z())});
    return out;
}

}  // namespace pcb
