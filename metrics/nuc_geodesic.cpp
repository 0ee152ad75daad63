// NUC with geodesic disks (docs/metrics.md "NUC", `nuc_geodesic`): the same points, centres, radius
// and densities as `nuc` (metrics/nuc.cpp, same derived seed, so the two compare disk by disk), but
// n_i counts the projected points whose exact geodesic distance on the mesh from centre i is <= r,
// computed with CGAL's Surface_mesh_shortest_path (Chen-Han / Xin-Wang style cone tree, exact up
// to double rounding; kernel Epick).
//
// Per disk, only the part of the mesh a geodesic of length <= r can reach is handed to CGAL: such
// a path stays inside the Euclidean ball B(c, r), so the submesh is the set of triangles meeting
// that ball (exact triangle-sphere test through the closest point on each triangle, triangles
// found through an AABB tree), restricted to the edge-connected part holding the centre's
// triangle (vertices at the same position count as one, so a triangle soup is one surface, as
// for `nuc`). Within it every vertex is split into its edge-connected fans (a pinched vertex of the
// submesh lies outside the ball, so no path of length <= r goes through it), triangles are
// oriented consistently from the centre's, zero-area triangles and non-manifold edges (3 or more
// triangles) are left out (no path crosses them). Since a geodesic is never shorter than the
// chord, the candidates are the projected points within Euclidean distance r of the centre
// (exactly the set `nuc` counts before its component test); a candidate counts when its triangle
// is in the submesh and its geodesic distance is <= r. So n_i(nuc_geodesic) <= n_i(nuc) disk by
// disk, by construction as in the exact geometry.

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/Surface_mesh_shortest_path.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <thread>

#include "core/error.hpp"
#include "core/hash.hpp"
#include "core/knn.hpp"
#include "datasets/sampling.hpp"
#include "metrics/cache.hpp"
#include "metrics/pooling.hpp"

namespace pcb {
namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using SurfaceMesh = CGAL::Surface_mesh<Kernel::Point_3>;
using Traits = CGAL::Surface_mesh_shortest_path_traits<Kernel, SurfaceMesh>;
using ShortestPath = CGAL::Surface_mesh_shortest_path<Traits>;
using FaceIndex = SurfaceMesh::Face_index;
using VertexIndex = SurfaceMesh::Vertex_index;
using Tri = std::array<Vec3d, 3>;

// AABB tree over the triangles, for "every triangle meeting the ball B(c, r)".
class TriangleTree {
public:
    TriangleTree(const std::vector<Tri>& tri, const std::vector<char>& skip) : tri_(tri) {
        for (int32_t t = 0; t < static_cast<int32_t>(tri.size()); ++t)
            if (!skip[t]) order_.push_back(t);
        for (const Tri& t : tri) centroid_.push_back((t[0] + t[1] + t[2]) / 3.0);
        if (!order_.empty()) build(0, static_cast<int32_t>(order_.size()));
    }

    // Triangles whose closest point to c is within distance r (appended to `out`, unsorted).
    void query(const Vec3d& c, double r, std::vector<int32_t>& out) const {
        if (nodes_.empty()) return;
        const double r2 = r * r;
        int32_t stack[128];
        int size = 0;
        stack[size++] = 0;
        while (size > 0) {
            const Node& n = nodes_[stack[--size]];
            if (n.box.squaredExteriorDistance(c) > r2) continue;
            if (n.left < 0) {
                for (int32_t k = n.begin; k < n.end; ++k) {
                    const Tri& t = tri_[order_[k]];
                    if ((closest_point_on_triangle(c, t[0], t[1], t[2]) - c).squaredNorm() <= r2)
                        out.push_back(order_[k]);
                }
            } else {
                stack[size++] = n.left;
                stack[size++] = n.right;
            }
        }
    }

private:
    struct Node {
        Eigen::AlignedBox3d box;
        int32_t left = -1, right = -1, begin = 0, end = 0;
    };
    // Node boxes bottom-up (a leaf from its triangles, a node from its children); the split is
    // at the median centroid along the longest side of the centroids' box.
    int32_t build(int32_t begin, int32_t end) {  // depth <= log2(T) + 1: the stack above is ample
        const auto id = static_cast<int32_t>(nodes_.size());
        nodes_.emplace_back();
        if (end - begin <= 4) {
            Eigen::AlignedBox3d box;
            for (int32_t k = begin; k < end; ++k)
                for (const Vec3d& v : tri_[order_[k]]) box.extend(v);
            nodes_[id].box = box;
            nodes_[id].begin = begin, nodes_[id].end = end;
            return id;
        }
        double lo[3] = {HUGE_VAL, HUGE_VAL, HUGE_VAL}, hi[3] = {-HUGE_VAL, -HUGE_VAL, -HUGE_VAL};
        for (int32_t k = begin; k < end; ++k) {
            const double* c = centroid_[order_[k]].data();
            for (int d = 0; d < 3; ++d)
                lo[d] = std::min(lo[d], c[d]), hi[d] = std::max(hi[d], c[d]);
        }
        int axis = 0;
        for (int d = 1; d < 3; ++d)
            if (hi[d] - lo[d] > hi[axis] - lo[axis]) axis = d;
        const int32_t mid = (begin + end) / 2;
        std::nth_element(order_.begin() + begin, order_.begin() + mid, order_.begin() + end,
                         [&](int32_t a, int32_t b) {
                             return centroid_[a][axis] < centroid_[b][axis] ||
                                    (centroid_[a][axis] == centroid_[b][axis] && a < b);
                         });
        const int32_t left = build(begin, mid), right = build(mid, end);
        nodes_[id].left = left, nodes_[id].right = right;
        nodes_[id].box = nodes_[left].box.merged(nodes_[right].box);
        return id;
    }
    const std::vector<Tri>& tri_;
    std::vector<Vec3d> centroid_;
    std::vector<int32_t> order_;
    std::vector<Node> nodes_;
};

struct UnionFind {
    std::vector<int32_t> parent;
    void reset(size_t n) {
        parent.resize(n);
        std::iota(parent.begin(), parent.end(), 0);
    }
    int32_t find(int32_t x) {
        while (parent[x] != x) x = parent[x] = parent[parent[x]];
        return x;
    }
    void unite(int32_t a, int32_t b) { parent[find(a)] = find(b); }
};

// Barycentric coordinates clamped to [0, 1] and summing to 1 (CGAL classifies edge and vertex
// locations by exact zeros).
std::array<double, 3> clean_bary(const Vec3d& b) {
    std::array<double, 3> w{};
    double s = 0;
    for (int k = 0; k < 3; ++k) s += w[k] = b[k] > 1e-12 ? b[k] : 0.0;
    if (s <= 0) return {1.0, 0.0, 0.0};
    for (double& x : w) x /= s;
    return w;
}

// Everything one disk needs, shared read-only by the worker threads.
struct Shared {
    const Mesh& mesh;
    const std::vector<int32_t>& weld;  // vertex -> first vertex at the same position
    const std::vector<Tri>& tri;
    const TriangleTree& tree;
    const KdTree& points_tree;
    const std::vector<SurfacePoint>& on_mesh;
    double r = 0;
};

// Per-thread scratch: the local index of every mesh triangle in the current submesh (-1 when not
// in it), reset after each disk.
class DiskCounter {
public:
    explicit DiskCounter(const Shared& s) : s_(s), local_(s.mesh.triangles.size(), -1) {}

    size_t count(const Vec3f& centre_f, int32_t centre_tri) {
        const Tri& ct = s_.tri[centre_tri];
        Vec3d cb;
        const Vec3d c =
            closest_point_on_triangle(centre_f.cast<double>(), ct[0], ct[1], ct[2], &cb);
        tris_.clear();
        s_.tree.query(c, s_.r * (1 + 1e-12), tris_);
        std::sort(tris_.begin(), tris_.end());
        for (size_t k = 0; k < tris_.size(); ++k) local_[tris_[k]] = static_cast<int32_t>(k);
        size_t n = 0;
        if (local_[centre_tri] >= 0) n = count_in_submesh(centre_f, centre_tri, cb);
        for (int32_t t : tris_) local_[t] = -1;
        return n;
    }

private:
    struct Edge {
        uint64_t key;
        int32_t tri;  // local index
        int corner;   // the edge runs from corner `corner` to corner (corner + 1) % 3
        bool operator<(const Edge& o) const {
            return key < o.key ||
                   (key == o.key && (tri < o.tri || (tri == o.tri && corner < o.corner)));
        }
    };

    int32_t vertex(int32_t local, int corner) const {
        return s_.weld[s_.mesh.triangles[tris_[local]][corner % 3]];
    }

    size_t count_in_submesh(const Vec3f& centre_f, int32_t centre_tri, const Vec3d& centre_bary) {
        const auto m = static_cast<int32_t>(tris_.size());
        // Manifold edges (exactly two triangles) join triangles and their corners.
        edges_.clear();
        for (int32_t t = 0; t < m; ++t)
            for (int k = 0; k < 3; ++k) {
                const auto a = static_cast<uint32_t>(vertex(t, k)),
                           b = static_cast<uint32_t>(vertex(t, k + 1));
                edges_.push_back({(uint64_t(std::min(a, b)) << 32) | std::max(a, b), t, k});
            }
        std::sort(edges_.begin(), edges_.end());
        corners_.reset(3 * static_cast<size_t>(m));
        adjacency_.assign(3 * static_cast<size_t>(m), {-1, false});
        for (size_t i = 0; i < edges_.size();) {
            size_t j = i;
            while (j < edges_.size() && edges_[j].key == edges_[i].key) ++j;
            if (j - i == 2) {
                const Edge &e = edges_[i], &f = edges_[i + 1];
                const bool same_direction = vertex(e.tri, e.corner) == vertex(f.tri, f.corner);
                const int32_t e0 = 3 * e.tri + e.corner, e1 = 3 * e.tri + (e.corner + 1) % 3;
                const int32_t f0 = 3 * f.tri + f.corner, f1 = 3 * f.tri + (f.corner + 1) % 3;
                corners_.unite(e0, same_direction ? f0 : f1);
                corners_.unite(e1, same_direction ? f1 : f0);
                adjacency_[3 * e.tri + e.corner] = {f.tri, same_direction};
                adjacency_[3 * f.tri + f.corner] = {e.tri, same_direction};
            }
            i = j;
        }
        // The centre's part, breadth first, each triangle oriented like the one it was reached
        // from (a triangle that meets its neighbours both ways, on a non-orientable strip, keeps
        // its first orientation; CGAL then rejects it and it is left out).
        const int32_t centre_local = local_[centre_tri];
        flip_.assign(m, 0);
        seen_.assign(m, 0);
        queue_.assign(1, centre_local);
        seen_[centre_local] = 1;
        for (size_t q = 0; q < queue_.size(); ++q) {
            const int32_t t = queue_[q];
            for (int k = 0; k < 3; ++k) {
                const auto [u, same_direction] = adjacency_[3 * t + k];
                if (u < 0 || seen_[u]) continue;
                seen_[u] = 1;
                flip_[u] = static_cast<char>(same_direction ? !flip_[t] : flip_[t]);
                queue_.push_back(u);
            }
        }
        // Build the Surface_mesh in that order. A face CGAL refuses is moved to the end and the
        // mesh rebuilt (a vertex left isolated would upset Surface_mesh_shortest_path); refused
        // again, it is left out.
        face_.assign(m, FaceIndex());
        deferred_.assign(m, 0);
        for (;;) {
            SurfaceMesh sm;
            root_vertex_.assign(3 * static_cast<size_t>(m), VertexIndex());
            corner_vertex_.assign(3 * static_cast<size_t>(m), VertexIndex());
            bool refused = false;
            for (size_t q = 0; q < queue_.size() && !refused; ++q) {
                const int32_t t = queue_[q];
                if (!seen_[t]) continue;
                for (int k = 0; k < 3; ++k) {
                    VertexIndex& v = root_vertex_[corners_.find(3 * t + k)];
                    if (v == VertexIndex()) {
                        const Vec3f& p = s_.mesh.vertices[vertex(t, k)];
                        v = sm.add_vertex(Kernel::Point_3(p.x(), p.y(), p.z()));
                    }
                    corner_vertex_[3 * t + k] = v;
                }
                const VertexIndex* v = &corner_vertex_[3 * t];
                face_[t] = flip_[t] ? sm.add_face(v[0], v[2], v[1]) : sm.add_face(v[0], v[1], v[2]);
                if (face_[t] != SurfaceMesh::null_face()) continue;
                refused = true;
                if (deferred_[t]) {
                    seen_[t] = 0;
                } else {
                    deferred_[t] = 1;
                    queue_.erase(queue_.begin() + static_cast<std::ptrdiff_t>(q));
                    queue_.push_back(t);
                }
            }
            if (!refused) return query(sm, centre_f, centre_local, centre_bary);
        }
    }

    // CGAL's barycentric order for face f: source(halfedge(f)), target(halfedge(f)),
    // target(next(halfedge(f))).
    std::pair<FaceIndex, std::array<double, 3>> location(const SurfaceMesh& sm, int32_t t,
                                                         const Vec3d& bary) const {
        const FaceIndex f = face_[t];
        const auto h = sm.halfedge(f);
        const VertexIndex cgal[3] = {sm.source(h), sm.target(h), sm.target(sm.next(h))};
        const std::array<double, 3> w = clean_bary(bary);
        std::array<double, 3> out{};
        for (int j = 0; j < 3; ++j)
            for (int k = 0; k < 3; ++k)
                if (corner_vertex_[3 * t + k] == cgal[j]) out[j] = w[k];
        return {f, out};
    }

    size_t query(const SurfaceMesh& sm, const Vec3f& centre_f, int32_t centre_local,
                 const Vec3d& centre_bary) {
        ShortestPath paths(sm);
        auto [cf, cw] = location(sm, centre_local, centre_bary);
        // Keep the source strictly inside its face (CGAL mishandles a source on a border edge,
        // CGAL issue 6681); the shift is below 1e-9 of the face size.
        double sum = 0;
        for (double& x : cw) sum += x = std::max(x, 1e-9);
        for (double& x : cw) x /= sum;
        paths.add_source_point(cf, cw);
        paths.build_sequence_tree();
        size_t n = 0;
        for (size_t j : s_.points_tree.within(centre_f, s_.r)) {
            const SurfacePoint& q = s_.on_mesh[j];
            if (q.triangle < 0) continue;
            const int32_t t = local_[q.triangle];
            if (t < 0 || !seen_[t]) continue;
            const auto [f, w] = location(sm, t, q.bary);
            const double d = paths.shortest_distance_to_source_points(f, w).first;
            n += d >= 0 && d <= s_.r;
        }
        return n;
    }

    const Shared& s_;
    std::vector<int32_t> local_;
    std::vector<int32_t> tris_;
    std::vector<Edge> edges_;
    UnionFind corners_;
    std::vector<std::pair<int32_t, bool>> adjacency_;  // per local edge: neighbour, same direction
    std::vector<char> flip_, seen_;
    std::vector<int32_t> queue_;
    std::vector<FaceIndex> face_;
    std::vector<char> deferred_;
    std::vector<VertexIndex> root_vertex_;    // per corner class (its root)
    std::vector<VertexIndex> corner_vertex_;  // per corner
};

// Vertices at the same position are one vertex (a triangle soup, as STL-derived or per-face-vertex
// meshes are, is one surface, as for `nuc`): each vertex maps to the lowest index at its position.
std::vector<int32_t> weld_coincident(const std::vector<Vec3f>& v) {
    std::vector<int32_t> order(v.size()), weld(v.size());
    std::iota(order.begin(), order.end(), 0);
    auto less = [&](int32_t a, int32_t b) {
        return std::lexicographical_compare(v[a].data(), v[a].data() + 3, v[b].data(),
                                            v[b].data() + 3);
    };
    std::stable_sort(order.begin(), order.end(), less);
    for (size_t i = 0; i < order.size(); ++i)
        weld[order[i]] = i > 0 && !less(order[i - 1], order[i]) ? weld[order[i - 1]] : order[i];
    return weld;
}

std::map<std::string, double> nuc_geodesic(const MetricInput& in, const Params& params) {
    const double p = params.real("p");
    const auto disks = static_cast<size_t>(params.integer("disks"));
    const auto on_mesh = pred_on_mesh(in, "nuc_geodesic");  // also checks P and the mesh
    const Mesh& mesh = *in.mesh;
    std::vector<Tri> tri;
    std::vector<char> degenerate;
    tri.reserve(mesh.triangles.size());
    for (const auto& t : mesh.triangles) {
        tri.push_back({mesh.vertices[t[0]].cast<double>(), mesh.vertices[t[1]].cast<double>(),
                       mesh.vertices[t[2]].cast<double>()});
        const Tri& v = tri.back();
        degenerate.push_back((v[1] - v[0]).cross(v[2] - v[0]).squaredNorm() == 0.0);
    }
    const TriangleTree tree(tri, degenerate);
    std::vector<Vec3f> projected;
    projected.reserve(on_mesh->size());
    for (const auto& s : *on_mesh) projected.push_back(s.point.cast<float>());
    const KdTree points_tree(projected);

    std::mt19937_64 rng(derive_seed(in.seed, "nuc"));  // the centres of `nuc`
    std::vector<int32_t> centre_triangle;
    const Cloud centres = sample_surface_uniform(mesh, disks, rng, false, &centre_triangle);
    const double r = std::sqrt(mesh.area() * p / M_PI);
    const double expected = static_cast<double>(projected.size()) * p;
    const std::vector<int32_t> weld = weld_coincident(mesh.vertices);
    const Shared shared{mesh, weld, tri, tree, points_tree, *on_mesh, r};

    std::vector<double> density(disks);
    const size_t threads =
        std::min(disks, static_cast<size_t>(std::max(1, in.threads)));  // disks are independent
    auto work = [&](size_t part) {
        DiskCounter counter(shared);
        for (size_t i = part; i < disks; i += threads)
            density[i] = static_cast<double>(counter.count(centres.points[i], centre_triangle[i])) /
                         expected;
    };
    if (threads == 1) {
        work(0);
    } else {
        std::vector<std::thread> pool;
        for (size_t t = 0; t < threads; ++t) pool.emplace_back(work, t);
        for (auto& t : pool) t.join();
    }
    const std::string name = "nuc_geodesic@" + json(p).dump();
    add_pool_stats(in, name, moment_stats(density));
    return {{name, population_std(density)}};
}

PCB_REGISTER_METRIC(
    "nuc_geodesic", nuc_geodesic, 1,
    "normalized uniformity coefficient (PU-Net) with exact geodesic disks (CGAL "
    "Surface_mesh_shortest_path) of area share p on the mesh, the same D seeded centres as nuc, "
    "points projected onto the mesh first; reported as nuc_geodesic@p. Cost: per disk one "
    "shortest-path cone tree on the triangles meeting the ball of radius r (about p T + boundary "
    "triangles of the T, super-linear in that count) plus one query per point within Euclidean "
    "distance r (about N p): 0.14 / 0.29 / 0.47 ms a disk at p = 0.002 / 0.004 / 0.006 on fandisk "
    "(13k faces, 8192 points), 45-110x nuc (bench_nuc); parallel over the run's threads",
    params(param("p", 0.002, in_open_closed(0.0, 1.0), "disk area as a share of the mesh area"),
           param("disks", 9000, at_least(1), "number of disks D", "disks")),
    output("nuc_geodesic", Direction::lower, "", "population std of the geodesic disk densities")
        .pooled(pool_std));

}  // namespace
}  // namespace pcb
