#include "core/mesh_bvh.hpp"

#include <algorithm>
#include <limits>
#include <thread>

#include "core/error.hpp"
#include "core/parallel.hpp"

namespace pcb {

namespace {

// Closest point of segment [a, b] to p, as the parameter t in [0, 1] (0 for a point segment).
double segment_t(const Vec3d& p, const Vec3d& a, const Vec3d& b) {
    const Vec3d ab = b - a;
    const double len_sq = ab.squaredNorm();
    return len_sq > 0 ? std::clamp((p - a).dot(ab) / len_sq, 0.0, 1.0) : 0.0;
}

// A triangle with (near) zero area: the closest point lies on one of its edges.
Vec3d closest_on_degenerate(const Vec3d& p, const Vec3d& a, const Vec3d& b, const Vec3d& c,
                            Vec3d* bary) {
    const double t_ab = segment_t(p, a, b), t_bc = segment_t(p, b, c), t_ca = segment_t(p, c, a);
    const Vec3d q_ab = a + t_ab * (b - a), q_bc = b + t_bc * (c - b), q_ca = c + t_ca * (a - c);
    const double d_ab = (q_ab - p).squaredNorm(), d_bc = (q_bc - p).squaredNorm(),
                 d_ca = (q_ca - p).squaredNorm();
    Vec3d w(1 - t_ab, t_ab, 0), q = q_ab;
    if (d_bc < d_ab && d_bc <= d_ca)
        w = Vec3d(0, 1 - t_bc, t_bc), q = q_bc;
    else if (d_ca < d_ab && d_ca < d_bc)
        w = Vec3d(t_ca, 0, 1 - t_ca), q = q_ca;
    if (bary) *bary = w;
    return q;
}

}  // namespace

Vec3d closest_point_on_triangle(const Vec3d& p, const Vec3d& a, const Vec3d& b, const Vec3d& c,
                                Vec3d* bary) {
    auto out = [&](double u, double v, double w) {
        if (bary) *bary = Vec3d(u, v, w);
        return Vec3d(u * a + v * b + w * c);
    };
    const Vec3d ab = b - a, ac = c - a, ap = p - a;
    const double scale = std::max(ab.squaredNorm(), ac.squaredNorm());
    if (ab.cross(ac).squaredNorm() <= 1e-24 * scale * scale)  // Ericson's divisions need area
        return closest_on_degenerate(p, a, b, c, bary);
    const double d1 = ab.dot(ap), d2 = ac.dot(ap);
    if (d1 <= 0 && d2 <= 0) return out(1, 0, 0);  // vertex region A
    const Vec3d bp = p - b;
    const double d3 = ab.dot(bp), d4 = ac.dot(bp);
    if (d3 >= 0 && d4 <= d3) return out(0, 1, 0);  // vertex region B
    const double vc = d1 * d4 - d3 * d2;
    if (vc <= 0 && d1 >= 0 && d3 <= 0) {  // edge AB
        const double v = d1 / (d1 - d3);
        return out(1 - v, v, 0);
    }
    const Vec3d cp = p - c;
    const double d5 = ab.dot(cp), d6 = ac.dot(cp);
    if (d6 >= 0 && d5 <= d6) return out(0, 0, 1);  // vertex region C
    const double vb = d5 * d2 - d1 * d6;
    if (vb <= 0 && d2 >= 0 && d6 <= 0) {  // edge AC
        const double w = d2 / (d2 - d6);
        return out(1 - w, 0, w);
    }
    const double va = d3 * d6 - d5 * d4;
    if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {  // edge BC
        const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return out(0, 1 - w, w);
    }
    const double denom = 1.0 / (va + vb + vc);  // inside the face
    const double v = vb * denom, w = vc * denom;
    return out(1 - v - w, v, w);
}

MeshBvh::MeshBvh(const Mesh& mesh) : mesh_(mesh) {
    if (mesh.triangles.empty()) throw Error("MeshBvh: the mesh has no triangles");
    mesh.check("MeshBvh");
    tri_.reserve(mesh.triangles.size());
    for (const auto& t : mesh.triangles) {
        tri_.push_back({mesh.vertices[t[0]].cast<double>(), mesh.vertices[t[1]].cast<double>(),
                        mesh.vertices[t[2]].cast<double>()});
        centroid_.push_back((tri_.back()[0] + tri_.back()[1] + tri_.back()[2]) / 3.0);
        const auto& v = tri_.back();
        degenerate_.push_back((v[1] - v[0]).cross(v[2] - v[0]).squaredNorm() == 0.0);
    }
    order_.resize(tri_.size());
    for (size_t i = 0; i < order_.size(); ++i) order_[i] = static_cast<int32_t>(i);
    nodes_.reserve(2 * tri_.size() / 2 + 1);
    build(0, static_cast<int32_t>(order_.size()));
}

int32_t MeshBvh::build(int32_t begin, int32_t end) {
    const auto index = static_cast<int32_t>(nodes_.size());
    nodes_.emplace_back();
    Eigen::AlignedBox3d box, cbox;
    for (int32_t i = begin; i < end; ++i) {
        for (const auto& v : tri_[order_[i]]) box.extend(v);
        cbox.extend(centroid_[order_[i]]);
    }
    nodes_[index].box = box;
    if (end - begin <= 4) {
        nodes_[index].begin = begin, nodes_[index].end = end;
        return index;
    }
    int axis = 0;
    cbox.sizes().maxCoeff(&axis);
    const int32_t mid = begin + (end - begin) / 2;
    std::nth_element(order_.begin() + begin, order_.begin() + mid, order_.begin() + end,
                     [&](int32_t a, int32_t b) {
                         return centroid_[a][axis] < centroid_[b][axis] ||
                                (centroid_[a][axis] == centroid_[b][axis] && a < b);
                     });
    const int32_t left = build(begin, mid);
    const int32_t right = build(mid, end);
    nodes_[index].left = left, nodes_[index].right = right;
    return index;
}

SurfacePoint MeshBvh::closest(const Vec3d& q) const {
    SurfacePoint best;
    double best_sq = std::numeric_limits<double>::infinity();
    int32_t stack[128];
    int top = 0;
    stack[top++] = 0;
    while (top > 0) {
        const Node& n = nodes_[stack[--top]];
        if (n.box.squaredExteriorDistance(q) >= best_sq) continue;
        if (n.left < 0) {
            for (int32_t i = n.begin; i < n.end; ++i) {
                const int32_t t = order_[i];
                Vec3d bary;
                const Vec3d c =
                    closest_point_on_triangle(q, tri_[t][0], tri_[t][1], tri_[t][2], &bary);
                const double sq = (c - q).squaredNorm();
                // Ties (a shared edge or vertex): prefer a face with an area, so the normal at
                // the closest point is defined; then the lower index.
                const bool better =
                    sq < best_sq || (sq == best_sq && (degenerate_[best.triangle] != degenerate_[t]
                                                           ? !degenerate_[t]
                                                           : t < best.triangle));
                if (better) {
                    best_sq = sq, best.point = c, best.triangle = t, best.bary = bary;
                }
            }
            continue;
        }
        // Visit the nearer child first: push it last.
        const double dl = nodes_[n.left].box.squaredExteriorDistance(q);
        const double dr = nodes_[n.right].box.squaredExteriorDistance(q);
        if (dl < dr) {
            stack[top++] = n.right, stack[top++] = n.left;
        } else {
            stack[top++] = n.left, stack[top++] = n.right;
        }
    }
    best.dist = std::sqrt(best_sq);
    return best;
}

Vec3d MeshBvh::triangle_normal(int32_t t) const {
    const Vec3d n = (tri_[t][1] - tri_[t][0]).cross(tri_[t][2] - tri_[t][0]);
    const double len = n.norm();
    return len > 0 ? Vec3d(n / len) : Vec3d::Zero();
}

std::vector<SurfacePoint> closest_points(const MeshBvh& bvh, const std::vector<Vec3f>& points,
                                         int threads) {
    std::vector<SurfacePoint> out(points.size());
    auto work = [&](size_t begin, size_t end, size_t) {
        for (size_t i = begin; i < end; ++i) out[i] = bvh.closest(points[i].cast<double>());
    };
    parallel_ranges(points.size(), threads_for(points.size(), threads, 256), work);
    return out;
}

}  // namespace pcb
