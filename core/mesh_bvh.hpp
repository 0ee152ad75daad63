// Exact closest point on a triangle mesh through a bounding-volume hierarchy (AABB tree, median
// split), in double precision. Written here rather than taken from CGAL's AABB_tree or Open3D's
// RaycastingScene so the core stays free of their headers and works in double (RaycastingScene
// is float); tests/test_mesh_bvh.cpp checks it against the brute force over every triangle.
#pragma once

#include <array>
#include <vector>

#include "core/types.hpp"

namespace pcb {

/// Closest point of triangle (a, b, c) to p (Ericson, Real-Time Collision Detection, 5.1.5).
/// Returns the point; `bary` gets its barycentric coordinates (weights of a, b, c).
Vec3d closest_point_on_triangle(const Vec3d& p, const Vec3d& a, const Vec3d& b, const Vec3d& c,
                                Vec3d* bary = nullptr);

struct SurfacePoint {
    Vec3d point;      // closest point on the surface
    double dist = 0;  // Euclidean distance from the query
    int32_t triangle = -1;
    Vec3d bary;  // barycentric coordinates in that triangle
};

class MeshBvh {
public:
    explicit MeshBvh(const Mesh& mesh);  // keeps a reference: the mesh must outlive the tree
    /// The closest surface point to q (exact up to double rounding).
    SurfacePoint closest(const Vec3d& q) const;
    /// Unit normal of triangle t (right-hand rule; zero for a degenerate triangle).
    Vec3d triangle_normal(int32_t t) const;
    const Mesh& mesh() const { return mesh_; }

private:
    struct Node {
        Eigen::AlignedBox3d box;
        int32_t left = -1, right = -1;  // children, or -1 for a leaf
        int32_t begin = 0, end = 0;     // leaf: range in order_
    };
    int32_t build(int32_t begin, int32_t end);
    const Mesh& mesh_;
    std::vector<std::array<Vec3d, 3>> tri_;
    std::vector<Vec3d> centroid_;
    std::vector<char> degenerate_;  // zero-area triangles
    std::vector<int32_t> order_;
    std::vector<Node> nodes_;
};

/// For every point: the closest surface point (parallel over `threads`; the result does not
/// depend on the thread count).
std::vector<SurfacePoint> closest_points(const MeshBvh& bvh, const std::vector<Vec3f>& points,
                                         int threads = 1);

}  // namespace pcb
