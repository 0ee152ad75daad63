// First-hit ray casting through a bounding-volume hierarchy over the triangles (binned SAH
// build, float boxes, nearer-child-first traversal, Möller–Trumbore intersection).
//
// Written here because Debian's Open3D 0.16 RaycastingScene returns no hits at all (CastRays,
// TestOcclusions and CountIntersections report none on a single triangle: its Embree 3.13 is
// built with ray masks, which Open3D's rays do not set), and CGAL's AABB_tree ray queries are
// several times slower (benchmarks/bench_raycast.cpp has it as the peer); tests/test_raycast.cpp
// checks every hit against the brute force over all triangles.
#include "datasets/raycast.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <thread>

#include "core/error.hpp"
#include "core/parallel.hpp"

namespace pcb {

namespace {

struct Box {
    Vec3f lo = Vec3f::Constant(std::numeric_limits<float>::infinity());
    Vec3f hi = Vec3f::Constant(-std::numeric_limits<float>::infinity());
    void grow(const Vec3f& p) { lo = lo.cwiseMin(p), hi = hi.cwiseMax(p); }
    void grow(const Box& b) { lo = lo.cwiseMin(b.lo), hi = hi.cwiseMax(b.hi); }
    float area() const {
        const Vec3f d = (hi - lo).cwiseMax(0.f);
        return d.x() * d.y() + d.y() * d.z() + d.z() * d.x();
    }
};

struct Node {
    float lo[3], hi[3];
    int32_t first = 0;  // inner: index of the left child (the right one follows); leaf: first tri
    int32_t count = 0;  // 0 for inner nodes
};

constexpr int kLeafSize = 4;
constexpr int kBins = 16;

}  // namespace

struct RayCaster::Impl {
    std::vector<Vec3f> v0, e1, e2;  // triangle a, b - a, c - a (in BVH order)
    std::vector<uint32_t> id;       // BVH order -> mesh triangle index
    std::vector<Vec3f> normals;     // by mesh triangle, right-hand rule
    std::vector<Node> nodes;

    std::vector<Box> tri_box;
    std::vector<Vec3f> centroid;
    std::vector<uint32_t> order;

    void build(int32_t node, uint32_t begin, uint32_t end) {
        Box box, cbox;
        for (uint32_t i = begin; i < end; ++i)
            box.grow(tri_box[order[i]]), cbox.grow(centroid[order[i]]);
        Node& n = nodes[node];
        for (int a = 0; a < 3; ++a) n.lo[a] = box.lo[a], n.hi[a] = box.hi[a];
        const uint32_t count = end - begin;
        int axis = 0;
        const Vec3f ext = cbox.hi - cbox.lo;
        if (ext.y() > ext[axis]) axis = 1;
        if (ext.z() > ext[axis]) axis = 2;
        if (count <= kLeafSize || !(ext[axis] > 0)) {
            n.first = static_cast<int32_t>(begin), n.count = static_cast<int32_t>(count);
            return;
        }
        // Binned surface-area heuristic along the widest centroid axis.
        std::array<Box, kBins> bins;
        std::array<uint32_t, kBins> counts{};
        const float scale = kBins / ext[axis];
        auto bin_of = [&](uint32_t t) {
            return std::min(kBins - 1,
                            static_cast<int>((centroid[t][axis] - cbox.lo[axis]) * scale));
        };
        for (uint32_t i = begin; i < end; ++i) {
            const int b = bin_of(order[i]);
            bins[b].grow(tri_box[order[i]]);
            ++counts[b];
        }
        std::array<float, kBins> right_cost{};
        Box acc;
        uint32_t acc_n = 0;
        for (int b = kBins - 1; b > 0; --b) {
            acc.grow(bins[b]), acc_n += counts[b];
            right_cost[b] = acc_n ? acc.area() * acc_n : 0.f;
        }
        float best = std::numeric_limits<float>::infinity();
        int split = kBins / 2;
        acc = Box{}, acc_n = 0;
        for (int b = 0; b + 1 < kBins; ++b) {
            acc.grow(bins[b]), acc_n += counts[b];
            const float cost = (acc_n ? acc.area() * acc_n : 0.f) + right_cost[b + 1];
            if (acc_n && acc_n < count && cost < best) best = cost, split = b + 1;
        }
        const auto mid_it = std::partition(order.begin() + begin, order.begin() + end,
                                           [&](uint32_t t) { return bin_of(t) < split; });
        uint32_t mid = static_cast<uint32_t>(mid_it - order.begin());
        if (mid == begin || mid == end) {  // all centroids in one bin: split by count
            mid = begin + count / 2;
            std::nth_element(order.begin() + begin, order.begin() + mid, order.begin() + end,
                             [&](uint32_t a, uint32_t b) {
                                 return centroid[a][axis] < centroid[b][axis] ||
                                        (centroid[a][axis] == centroid[b][axis] && a < b);
                             });
        }
        const auto left = static_cast<int32_t>(nodes.size());
        nodes.emplace_back();
        nodes.emplace_back();
        nodes[node].first = left, nodes[node].count = 0;  // `n` may dangle after emplace_back
        build(left, begin, mid);
        build(left + 1, mid, end);
    }

    Hit cast(const Ray& ray) const {
        Hit hit;
        const Vec3f inv(1.f / ray.dir.x(), 1.f / ray.dir.y(), 1.f / ray.dir.z());
        float best = std::numeric_limits<float>::infinity();
        auto box_t = [&](const Node& n) {
            float t0 = 0.f, t1 = best;
            for (int a = 0; a < 3; ++a) {
                float tn = (n.lo[a] - ray.origin[a]) * inv[a];
                float tf = (n.hi[a] - ray.origin[a]) * inv[a];
                if (tn > tf) std::swap(tn, tf);
                t0 = tn > t0 ? tn : t0;  // NaN (0 * inf) leaves the bound unchanged
                t1 = tf < t1 ? tf : t1;
            }
            return t0 <= t1 ? t0 : std::numeric_limits<float>::infinity();
        };
        int32_t stack[128];
        int sp = 0;
        int32_t node = 0;
        if (box_t(nodes[0]) == std::numeric_limits<float>::infinity()) return hit;
        while (true) {
            const Node& n = nodes[node];
            if (n.count > 0) {
                for (int32_t i = n.first; i < n.first + n.count; ++i) {
                    // Möller–Trumbore.
                    const Vec3f p = ray.dir.cross(e2[i]);
                    const float det = e1[i].dot(p);
                    if (det == 0.f) continue;
                    const float inv_det = 1.f / det;
                    const Vec3f s = ray.origin - v0[i];
                    const float u = s.dot(p) * inv_det;
                    if (u < 0.f || u > 1.f) continue;
                    const Vec3f q = s.cross(e1[i]);
                    const float v = ray.dir.dot(q) * inv_det;
                    if (v < 0.f || u + v > 1.f) continue;
                    const float t = e2[i].dot(q) * inv_det;
                    if (t > 0.f && t < best) {
                        best = t;
                        hit.t = t, hit.u = u, hit.v = v, hit.triangle = id[i];
                    }
                }
            } else {
                const int32_t a = n.first, b = n.first + 1;
                const float ta = box_t(nodes[a]), tb = box_t(nodes[b]);
                const float inf = std::numeric_limits<float>::infinity();
                if (ta != inf && tb != inf) {
                    const bool a_first = ta <= tb;
                    stack[sp++] = a_first ? b : a;
                    node = a_first ? a : b;
                    continue;
                }
                if (ta != inf) {
                    node = a;
                    continue;
                }
                if (tb != inf) {
                    node = b;
                    continue;
                }
            }
            // Pop the next subtree that may still hold a nearer hit.
            bool found = false;
            while (sp > 0) {
                node = stack[--sp];
                if (box_t(nodes[node]) != std::numeric_limits<float>::infinity()) {
                    found = true;
                    break;
                }
            }
            if (!found) break;
        }
        if (hit.hit()) hit.normal = normals[hit.triangle];
        return hit;
    }
};

RayCaster::RayCaster(const Mesh& mesh) : impl_(std::make_unique<Impl>()) {
    mesh.check("ray casting scene");
    if (mesh.triangles.empty()) throw Error("ray casting scene: the mesh has no triangles");
    if (mesh.triangles.size() >= (1u << 31)) throw Error("ray casting scene: too many triangles");
    Impl& m = *impl_;
    const size_t n = mesh.triangles.size();
    m.normals.reserve(n), m.tri_box.resize(n), m.centroid.resize(n), m.order.resize(n);
    for (size_t t = 0; t < n; ++t) {
        const auto& tri = mesh.triangles[t];
        const Vec3f &a = mesh.vertices[tri[0]], &b = mesh.vertices[tri[1]],
                    &c = mesh.vertices[tri[2]];
        const Vec3f nrm = (b - a).cross(c - a);
        m.normals.push_back(nrm.norm() > 0 ? Vec3f(nrm.normalized()) : Vec3f::Zero());
        m.tri_box[t].grow(a), m.tri_box[t].grow(b), m.tri_box[t].grow(c);
        m.centroid[t] = (a + b + c) / 3.f;
        m.order[t] = static_cast<uint32_t>(t);
    }
    m.nodes.reserve(2 * n / kLeafSize + 16);
    m.nodes.emplace_back();
    m.build(0, 0, static_cast<uint32_t>(n));
    m.v0.reserve(n), m.e1.reserve(n), m.e2.reserve(n), m.id = m.order;
    for (uint32_t t : m.order) {
        const auto& tri = mesh.triangles[t];
        const Vec3f& a = mesh.vertices[tri[0]];
        m.v0.push_back(a);
        m.e1.push_back(mesh.vertices[tri[1]] - a);
        m.e2.push_back(mesh.vertices[tri[2]] - a);
    }
    m.tri_box.clear(), m.tri_box.shrink_to_fit();
    m.centroid.clear(), m.centroid.shrink_to_fit();
    m.order.clear(), m.order.shrink_to_fit();
}

RayCaster::~RayCaster() = default;

size_t RayCaster::triangles() const { return impl_->id.size(); }

std::vector<Hit> RayCaster::cast(const std::vector<Ray>& rays, int threads) const {
    std::vector<Hit> hits(rays.size());
    parallel_ranges(rays.size(), threads_for(rays.size(), threads, 4096),
                    [&](size_t lo, size_t hi, size_t) {
                        for (size_t i = lo; i < hi; ++i) hits[i] = impl_->cast(rays[i]);
                    });
    return hits;
}

}  // namespace pcb
