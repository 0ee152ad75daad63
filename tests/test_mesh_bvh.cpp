// core/mesh_bvh: closest_point_on_triangle against analytic cases for every Voronoi region and an
// independent reference (plane projection + segment clamps, and a fine barycentric grid);
// MeshBvh::closest against the brute force over every triangle on random soups and on the
// PU-GAN fandisk mesh; triangle normals; thread-count independence; meshes without faces.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>

#include "core/error.hpp"
#include "core/io.hpp"
#include "core/mesh_bvh.hpp"
#include "core/random.hpp"
#include "test_util.hpp"

namespace pcb {
namespace {

// Independent reference: the closest point of segment [a, b] (a point when a == b).
Vec3d ref_segment(const Vec3d& p, const Vec3d& a, const Vec3d& b) {
    const Vec3d ab = b - a;
    const double l2 = ab.squaredNorm();
    if (l2 == 0) return a;
    const double t = std::clamp((p - a).dot(ab) / l2, 0.0, 1.0);
    return a + t * ab;
}

// Independent reference: project onto the plane; inside -> that point, else the best of the three
// edges (also the answer for degenerate triangles, which are their edges).
Vec3d ref_triangle(const Vec3d& p, const Vec3d& a, const Vec3d& b, const Vec3d& c) {
    const Vec3d n = (b - a).cross(c - a);
    const double n2 = n.squaredNorm();
    const double scale = std::max({(b - a).squaredNorm(), (c - a).squaredNorm(), 1e-300});
    if (n2 > 1e-20 * scale * scale) {
        const Vec3d q = p - n * (n.dot(p - a) / n2);
        const double u = n.dot((c - b).cross(q - b)) / n2;
        const double v = n.dot((a - c).cross(q - c)) / n2;
        const double w = 1 - u - v;
        if (u >= 0 && v >= 0 && w >= 0) return q;
    }
    Vec3d best = ref_segment(p, a, b);
    for (const Vec3d& s : {ref_segment(p, b, c), ref_segment(p, c, a)})
        if ((s - p).squaredNorm() < (best - p).squaredNorm()) best = s;
    return best;
}

// Smallest distance from p to the points u a + v b + w c on an n x n barycentric grid.
double grid_min(const Vec3d& p, const Vec3d& a, const Vec3d& b, const Vec3d& c, int n) {
    double best = std::numeric_limits<double>::infinity();
    for (int i = 0; i <= n; ++i)
        for (int j = 0; i + j <= n; ++j) {
            const double u = double(i) / n, v = double(j) / n;
            best = std::min(best, (u * a + v * b + (1 - u - v) * c - p).norm());
        }
    return best;
}

Vec3d rand_vec(std::mt19937_64& rng, double lo, double hi) {
    return Vec3d(lo + (hi - lo) * uniform01(rng), lo + (hi - lo) * uniform01(rng),
                 lo + (hi - lo) * uniform01(rng));
}

// Checks the library's answer for (p, a, b, c) against the reference and its own barycentrics.
void expect_closest(const Vec3d& p, const Vec3d& a, const Vec3d& b, const Vec3d& c, double tol) {
    Vec3d bary(-1, -1, -1);
    const Vec3d got = closest_point_on_triangle(p, a, b, c, &bary);
    const Vec3d want = ref_triangle(p, a, b, c);
    ASSERT_TRUE(got.allFinite()) << "p=" << p.transpose() << " a=" << a.transpose()
                                 << " b=" << b.transpose() << " c=" << c.transpose();
    EXPECT_NEAR((got - p).norm(), (want - p).norm(), tol) << "p=" << p.transpose();
    EXPECT_LT((got - want).norm(), 1e3 * tol + 1e-9 * (p - want).norm()) << "p=" << p.transpose();
    ASSERT_TRUE(bary.allFinite());
    EXPECT_NEAR(bary.sum(), 1.0, 1e-12);
    EXPECT_GE(bary.minCoeff(), -1e-12);
    EXPECT_LT((bary[0] * a + bary[1] * b + bary[2] * c - got).norm(), tol);
}

TEST(MeshBvh, ClosestPointOnTriangleEachVoronoiRegion) {
    const Vec3d a(0, 0, 0), b(1, 0, 0), c(0, 1, 0);
    struct Case {
        const char* region;
        Vec3d p, point, bary;
    };
    const Case cases[] = {
        {"face", {0.2, 0.3, 0.7}, {0.2, 0.3, 0}, {0.5, 0.2, 0.3}},
        {"face (in plane)", {0.25, 0.25, 0}, {0.25, 0.25, 0}, {0.5, 0.25, 0.25}},
        {"face (below)", {0.1, 0.1, -2}, {0.1, 0.1, 0}, {0.8, 0.1, 0.1}},
        {"vertex a", {-1, -1, 0.5}, {0, 0, 0}, {1, 0, 0}},
        {"vertex b", {2, -0.5, 1}, {1, 0, 0}, {0, 1, 0}},
        {"vertex c", {-0.5, 2, -1}, {0, 1, 0}, {0, 0, 1}},
        {"edge ab", {0.4, -1, 0.3}, {0.4, 0, 0}, {0.6, 0.4, 0}},
        {"edge ac", {-2, 0.6, 0}, {0, 0.6, 0}, {0.4, 0, 0.6}},
        {"edge bc", {1, 1, 0.5}, {0.5, 0.5, 0}, {0, 0.5, 0.5}},
        {"on vertex b", {1, 0, 0}, {1, 0, 0}, {0, 1, 0}},
        {"on edge bc", {0.3, 0.7, 0}, {0.3, 0.7, 0}, {0, 0.3, 0.7}},
    };
    for (const auto& k : cases) {
        Vec3d bary;
        const Vec3d got = closest_point_on_triangle(k.p, a, b, c, &bary);
        EXPECT_LT((got - k.point).norm(), 1e-12) << k.region << ": " << got.transpose();
        EXPECT_LT((bary - k.bary).norm(), 1e-12) << k.region << ": " << bary.transpose();
        // The same answer for the other vertex orders (weights permuted with them).
        const Vec3d g2 = closest_point_on_triangle(k.p, b, c, a);
        const Vec3d g3 = closest_point_on_triangle(k.p, c, b, a);
        EXPECT_LT((g2 - k.point).norm(), 1e-12) << k.region << " (b, c, a)";
        EXPECT_LT((g3 - k.point).norm(), 1e-12) << k.region << " (c, b, a)";
    }
    EXPECT_LT(
        (closest_point_on_triangle(Vec3d(0.2, 0.3, 0.7), a, b, c) - Vec3d(0.2, 0.3, 0)).norm(),
        1e-12);  // bary is optional
}

TEST(MeshBvh, ClosestPointOnTriangleMatchesReference) {
    std::mt19937_64 rng(11);
    for (int t = 0; t < 300; ++t) {
        Vec3d a = rand_vec(rng, -1, 1), b = rand_vec(rng, -1, 1), c = rand_vec(rng, -1, 1);
        if (t % 5 == 0) c = a + (b - a) * uniform01(rng) + rand_vec(rng, -1e-3, 1e-3);  // sliver
        for (int q = 0; q < 20; ++q) {
            const Vec3d p = rand_vec(rng, -2, 2);
            expect_closest(p, a, b, c, 1e-12);
            if (t % 20 == 0) {  // the grid points lie on the triangle: none may be closer
                Vec3d bary;
                const double d = (closest_point_on_triangle(p, a, b, c, &bary) - p).norm();
                const double g = grid_min(p, a, b, c, 200);
                EXPECT_LE(d, g + 1e-12);
                EXPECT_LT(g - d, 0.02);  // grid spacing bounds the gap
            }
        }
    }
}

TEST(MeshBvh, ClosestPointOnDegenerateTriangles) {
    const Vec3d o(0, 0, 0), x1(1, 0, 0), x2(2, 0, 0);
    struct Tri {
        const char* what;
        Vec3d a, b, c;
    };
    const Tri tris[] = {
        {"collinear a-b-c", o, x1, x2},
        {"collinear c middle", o, x2, x1},
        {"collinear a middle", x1, o, x2},
        {"a == b", o, o, x2},
        {"b == c", o, x2, x2},
        {"a == c", o, x2, o},
        {"a == b == c", x1, x1, x1},
    };
    std::mt19937_64 rng(12);
    for (const auto& t : tris) {
        SCOPED_TRACE(t.what);
        for (const Vec3d& p : {Vec3d(0.5, 1, 0), Vec3d(1.5, -1, 2), Vec3d(3, 0.5, 0),
                               Vec3d(-1, 0, 1), Vec3d(1, 0, 0)})
            expect_closest(p, t.a, t.b, t.c, 1e-12);
        for (int q = 0; q < 50; ++q) expect_closest(rand_vec(rng, -1, 3), t.a, t.b, t.c, 1e-12);
    }
}

// Nearly degenerate (but not exactly): Ericson's regions with a tiny area. The triangle lies
// within w = its width of its edges, so the distance is within w below the nearest edge's.
TEST(MeshBvh, ClosestPointOnSliverTriangles) {
    std::mt19937_64 rng(13);
    for (double sin : {1e-13, 1e-11, 1e-9, 1e-7, 1e-5}) {
        for (int t = 0; t < 100; ++t) {
            const Vec3d a = rand_vec(rng, -1, 1), b = rand_vec(rng, -1, 1);
            const Vec3d perp = (b - a).cross(rand_vec(rng, -1, 1)).normalized();
            const double w = sin * (b - a).norm();
            const Vec3d c = a + (2 * uniform01(rng) - 0.5) * (b - a) + w * perp;
            for (int q = 0; q < 20; ++q) {
                const Vec3d p = rand_vec(rng, -2, 2);
                Vec3d bary;
                const Vec3d got = closest_point_on_triangle(p, a, b, c, &bary);
                ASSERT_TRUE(got.allFinite() && bary.allFinite()) << "sin=" << sin;
                const double edges =
                    std::min({(ref_segment(p, a, b) - p).norm(), (ref_segment(p, b, c) - p).norm(),
                              (ref_segment(p, c, a) - p).norm()});
                const double d = (got - p).norm();
                EXPECT_LE(d, edges + 1e-12) << "sin=" << sin;
                EXPECT_GE(d, edges - 2 * w - 1e-12) << "sin=" << sin;
                EXPECT_NEAR(bary.sum(), 1.0, 1e-9) << "sin=" << sin;
                EXPECT_GE(bary.minCoeff(), -1e-9) << "sin=" << sin;
                EXPECT_LT((bary[0] * a + bary[1] * b + bary[2] * c - got).norm(), 1e-9);
            }
        }
    }
}

// A random triangle soup: n triangles of size ~`size` in the unit cube (optionally some of them
// degenerate: two equal vertices, or three collinear).
Mesh random_soup(size_t n, double size, uint64_t seed, bool degenerate = false) {
    std::mt19937_64 rng(seed);
    Mesh m;
    for (size_t i = 0; i < n; ++i) {
        const Vec3d c = rand_vec(rng, 0, 1);
        for (int k = 0; k < 3; ++k)
            m.vertices.push_back((c + rand_vec(rng, -size, size)).cast<float>());
        if (degenerate && i % 7 == 3) m.vertices[3 * i + 1] = m.vertices[3 * i];  // a == b
        if (degenerate && i % 7 == 5)                                             // collinear
            m.vertices[3 * i + 2] = 0.5f * (m.vertices[3 * i] + m.vertices[3 * i + 1]);
        const auto v = static_cast<int32_t>(3 * i);
        m.triangles.push_back({v, v + 1, v + 2});
    }
    return m;
}

Vec3d vert(const Mesh& m, int32_t t, int k) { return m.vertices[m.triangles[t][k]].cast<double>(); }

// Brute force over every triangle: the smallest distance.
double brute_dist(const Mesh& m, const Vec3d& q) {
    double best = std::numeric_limits<double>::infinity();
    for (size_t t = 0; t < m.triangles.size(); ++t) {
        const auto i = static_cast<int32_t>(t);
        best = std::min(best,
                        (ref_triangle(q, vert(m, i, 0), vert(m, i, 1), vert(m, i, 2)) - q).norm());
    }
    return best;
}

// Queries near the surface (a random surface point plus noise) and far from it.
std::vector<Vec3d> queries(const Mesh& m, size_t n, uint64_t seed) {
    std::mt19937_64 rng(seed);
    Eigen::AlignedBox3d box;
    for (const auto& v : m.vertices) box.extend(v.cast<double>());
    const double diag = box.diagonal().norm();
    std::vector<Vec3d> out;
    for (size_t i = 0; i < n; ++i) {
        if (i % 3 == 2) {  // far: outside the box, up to 10 diagonals away
            Vec3d dir = rand_vec(rng, -1, 1).normalized();
            out.push_back(box.center() + dir * diag * (1 + 10 * uniform01(rng)));
            continue;
        }
        const auto t = static_cast<int32_t>(uniform_index(rng, m.triangles.size()));
        double u = uniform01(rng), v = uniform01(rng);
        if (u + v > 1) u = 1 - u, v = 1 - v;
        const Vec3d s = vert(m, t, 0) + u * (vert(m, t, 1) - vert(m, t, 0)) +
                        v * (vert(m, t, 2) - vert(m, t, 0));
        out.push_back(s + rand_vec(rng, -0.02, 0.02) * diag);
    }
    return out;
}

void expect_matches_brute_force(const Mesh& m, const std::vector<Vec3d>& qs) {
    const MeshBvh bvh(m);
    EXPECT_EQ(&bvh.mesh(), &m);
    for (const Vec3d& q : qs) {
        const SurfacePoint s = bvh.closest(q);
        ASSERT_GE(s.triangle, 0);
        ASSERT_LT(s.triangle, static_cast<int32_t>(m.triangles.size()));
        const double want = brute_dist(m, q);
        const double tol = 1e-12 * std::max(1.0, want);
        EXPECT_NEAR(s.dist, want, tol) << "q=" << q.transpose();
        EXPECT_NEAR((s.point - q).norm(), s.dist, tol);
        const Vec3d a = vert(m, s.triangle, 0), b = vert(m, s.triangle, 1),
                    c = vert(m, s.triangle, 2);
        EXPECT_NEAR((ref_triangle(q, a, b, c) - q).norm(), s.dist, tol);  // on that triangle
        EXPECT_LT((s.bary[0] * a + s.bary[1] * b + s.bary[2] * c - s.point).norm(), 1e-9);
        EXPECT_NEAR(s.bary.sum(), 1.0, 1e-12);
    }
}

TEST(MeshBvh, ClosestOnMeshesOfOneDegenerateTriangle) {
    Mesh m;
    m.vertices = {Vec3f(0, 0, 0), Vec3f(2, 0, 0), Vec3f(1, 0, 0)};
    for (const std::array<int32_t, 3>& t :
         {std::array<int32_t, 3>{0, 0, 1}, {0, 1, 1}, {0, 1, 0}, {0, 1, 2}, {2, 2, 2}}) {
        m.triangles = {t};
        SCOPED_TRACE(::testing::Message() << t[0] << t[1] << t[2]);
        expect_matches_brute_force(m, queries(m, 60, 500));
    }
}

class MeshBvhSoup : public ::testing::TestWithParam<size_t> {};

TEST_P(MeshBvhSoup, ClosestMatchesBruteForce) {
    const size_t n = GetParam();
    const Mesh m = random_soup(n, n >= 1000 ? 0.05 : 0.3, 100 + n);
    expect_matches_brute_force(m, queries(m, 600, 200 + n));
    const Mesh d = random_soup(n, n >= 1000 ? 0.05 : 0.3, 300 + n, true);
    expect_matches_brute_force(d, queries(d, 600, 400 + n));
}

INSTANTIATE_TEST_SUITE_P(MeshBvh, MeshBvhSoup, ::testing::Values(1, 2, 5, 10, 1000));

std::string peer(const std::string& name) { return test::test_data("peers/" + name); }

TEST(MeshBvh, ClosestMatchesBruteForceOnFandisk) {
    const Mesh m = read_mesh(peer("pugan_fandisk.off"));
    ASSERT_EQ(m.triangles.size(), 5458u);
    std::vector<Vec3d> qs = queries(m, 900, 7);
    const Cloud out = read_cloud(peer("pugan_fandisk_out.xyz"));  // real near-surface points
    for (size_t i = 0; i < out.size(); i += 41) qs.push_back(out.points[i].cast<double>());
    for (size_t i = 0; i < m.vertices.size(); i += 97) qs.push_back(m.vertices[i].cast<double>());
    expect_matches_brute_force(m, qs);
}

TEST(MeshBvh, TriangleNormal) {
    Mesh m;
    m.vertices = {Vec3f(0, 0, 0), Vec3f(2, 0, 0), Vec3f(0, 3, 0), Vec3f(1, 1, 1), Vec3f(4, 4, 4)};
    m.triangles = {{0, 1, 2}, {0, 2, 1}, {0, 3, 4}, {1, 1, 1}, {0, 1, 3}};
    const MeshBvh bvh(m);
    EXPECT_LT((bvh.triangle_normal(0) - Vec3d(0, 0, 1)).norm(), 1e-15);
    EXPECT_LT((bvh.triangle_normal(1) - Vec3d(0, 0, -1)).norm(), 1e-15);
    EXPECT_EQ(bvh.triangle_normal(2), Vec3d::Zero());  // collinear
    EXPECT_EQ(bvh.triangle_normal(3), Vec3d::Zero());  // one vertex
    const Vec3d n4 = bvh.triangle_normal(4), want = Vec3d(0, -2, 2).normalized();
    EXPECT_LT((n4 - want).norm(), 1e-15);
    // On random soups: unit length, orthogonal to the edges, right-hand rule.
    const Mesh soup = random_soup(200, 0.3, 5);
    const MeshBvh sb(soup);
    for (int32_t t = 0; t < 200; ++t) {
        const Vec3d a = vert(soup, t, 0), b = vert(soup, t, 1), c = vert(soup, t, 2);
        const Vec3d n = sb.triangle_normal(t);
        EXPECT_NEAR(n.norm(), 1.0, 1e-12);
        EXPECT_NEAR(n.dot((b - a).normalized()), 0.0, 1e-12);
        EXPECT_NEAR(n.dot((c - a).normalized()), 0.0, 1e-12);
        EXPECT_GT(n.dot((b - a).cross(c - a)), 0.0);
    }
}

TEST(MeshBvh, ClosestPointsSameForOneAndThreeThreads) {
    const Mesh m = random_soup(1000, 0.05, 9);
    const MeshBvh bvh(m);
    std::vector<Vec3f> pts;
    for (const Vec3d& q : queries(m, 2000, 10)) pts.push_back(q.cast<float>());
    const auto one = closest_points(bvh, pts, 1);
    const auto three = closest_points(bvh, pts, 3);
    ASSERT_EQ(one.size(), pts.size());
    ASSERT_EQ(three.size(), pts.size());
    for (size_t i = 0; i < pts.size(); ++i) {
        const SurfacePoint direct = bvh.closest(pts[i].cast<double>());
        EXPECT_EQ(one[i].triangle, three[i].triangle) << i;
        EXPECT_EQ(one[i].dist, three[i].dist) << i;
        EXPECT_EQ(one[i].point, three[i].point) << i;
        EXPECT_EQ(one[i].bary, three[i].bary) << i;
        EXPECT_EQ(one[i].dist, direct.dist) << i;
        EXPECT_EQ(one[i].triangle, direct.triangle) << i;
    }
    EXPECT_TRUE(closest_points(bvh, {}, 3).empty());
}

TEST(MeshBvh, MeshWithoutTrianglesThrows) {
    Mesh empty;
    EXPECT_THROW(MeshBvh{empty}, Error);
    Mesh vertices_only;
    vertices_only.vertices = {Vec3f(0, 0, 0), Vec3f(1, 0, 0), Vec3f(0, 1, 0)};
    EXPECT_THROW(MeshBvh{vertices_only}, Error);
    Mesh bad_index = vertices_only;
    bad_index.triangles = {{0, 1, 3}};
    EXPECT_THROW(MeshBvh{bad_index}, Error);
}

}  // namespace
}  // namespace pcb
