// Core data types shared by every stage: clouds, meshes, keypoints, features, poses.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace pcb {

using Vec3f = Eigen::Vector3f;
using Vec3d = Eigen::Vector3d;

/// RGB colour, 8 bits per channel.
struct Rgb8 {
    uint8_t r = 0, g = 0, b = 0;
    bool operator==(const Rgb8& o) const { return r == o.r && g == o.g && b == o.b; }
};

/// A point cloud: float positions plus optional per-point fields. Each optional field is either
/// empty or has exactly one entry per point, never partly filled (see `check()`).
struct Cloud {
    std::vector<Vec3f> points;
    std::vector<Vec3f> normals;    // empty or size() entries
    std::vector<Rgb8> colors;      // empty or size() entries
    std::vector<float> intensity;  // empty or size() entries

    size_t size() const { return points.size(); }
    bool empty() const { return points.empty(); }
    bool has_normals() const { return !normals.empty(); }
    bool has_colors() const { return !colors.empty(); }
    bool has_intensity() const { return !intensity.empty(); }

    /// Appends point i of `other` with every optional field `other` carries; build the target
    /// with `other.empty_like()` (or empty) so the fields stay full.
    void push_from(const Cloud& other, size_t i);
    /// An empty cloud with the same optional fields as this one, capacity reserved.
    Cloud empty_like(size_t reserve = 0) const;
    /// Throws pcb::Error when an optional field is partly filled.
    void check(const std::string& where = "cloud") const;
};

/// The finite points of `cloud` (every coordinate finite) with every field it carries, in input
/// order, and, in `index` when given, the position of each in `cloud`. The one helper for "the
/// finite points and where they came from" that stages use before a library that cannot take
/// NaN, and to map results back.
Cloud finite_points(const Cloud& cloud, std::vector<size_t>* index = nullptr);
/// The positions in `cloud` of its finite points (what finite_points' `index` holds).
std::vector<size_t> finite_indices(const Cloud& cloud);

/// A triangle mesh.
struct Mesh {
    std::vector<Vec3f> vertices;
    std::vector<std::array<int32_t, 3>> triangles;

    /// Total surface area (double accumulation).
    double area() const;
    /// Throws pcb::Error when a triangle index is out of range.
    void check(const std::string& where = "mesh") const;
};

/// Detected keypoints.
struct Keypoints {
    std::vector<Vec3f> points;
    std::vector<int64_t> source_index;  // index into the input cloud, -1 when not an input point
    std::vector<float> response;        // detector response (larger = stronger)
    size_t size() const { return points.size(); }
};

/// One descriptor per keypoint, row-major keypoint x dim.
struct Features {
    std::string descriptor;
    int dim = 0;
    std::vector<float> data;  // size() * dim values
    size_t size() const { return dim == 0 ? 0 : data.size() / static_cast<size_t>(dim); }
    const float* row(size_t i) const { return data.data() + i * static_cast<size_t>(dim); }
};

/// Rigid pose. Named by frames at use: `T_target_source` maps source points into the target frame.
using Pose = Eigen::Isometry3d;

}  // namespace pcb
