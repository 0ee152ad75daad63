// nuc_geodesic (docs/metrics.md "NUC", geodesic disks) through the registry: agreement with the
// Euclidean `nuc` on the catalogue sphere for small p, the per-disk order n_geodesic <= n_nuc (a
// geodesic is never shorter than the chord), an exact twin on a folded strip (the geodesic distance
// there is the distance in the unfolded rectangle), a second component never counted, a triangle
// soup is one surface, determinism (also across thread counts) and errors. Per-disk counts are read
// from the pool stats of runs with disks = 1 ("sum" is then the one disk's density), the centre
// re-drawn here with the documented draw.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "core/error.hpp"
#include "core/hash.hpp"
#include "core/random.hpp"
#include "core/registry.hpp"
#include "datasets/catalogue.hpp"
#include "datasets/sampling.hpp"
#include "metric_test_util.hpp"
#include "metrics/cache.hpp"

namespace pcb {
namespace {

using Stats = std::map<std::string, double>;
using MetricRun = test::DiskMetricRun;

// The registered `metric` ("nuc" or "nuc_geodesic") with p and disks; value "<metric>@<p>".
// A shared cache reuses one projection across runs on the same P and mesh.
MetricRun run(const std::string& metric, const Cloud& pred, const Mesh& mesh, double p, int disks,
              uint64_t seed, int threads = 1, std::shared_ptr<MetricCache> cache = nullptr) {
    return test::run_disk_metric(metric, pred, mesh, p, disks, seed, threads, std::move(cache));
}

// The point count of the single disk of a disks = 1 run.
long one_disk_count(const MetricRun& r, size_t n_points, double p) {
    EXPECT_EQ(r.stats.at("n"), 1.0);
    return std::lround(r.stats.at("sum") * static_cast<double>(n_points) * p);
}

// The centre `nuc` and `nuc_geodesic` draw for a disks = 1 run with this seed, and its triangle.
Vec3d one_disk_centre(const Mesh& mesh, uint64_t seed, int32_t* triangle) {
    std::mt19937_64 rng(derive_seed(seed, "nuc"));
    std::vector<int32_t> tri;
    const Cloud c = sample_surface_uniform(mesh, 1, rng, false, &tri);
    *triangle = tri.at(0);
    return c.points.at(0).cast<double>();
}

double disk_radius(const Mesh& mesh, double p) { return std::sqrt(mesh.area() * p / M_PI); }

Mesh unit_mesh(const std::string& name) {  // catalogue mesh in its unit bounding sphere
    Mesh m = *catalogue_mesh(name);
    Vec3d c;
    double r;
    bounding_sphere(m.vertices, c, r);
    for (auto& v : m.vertices) v = ((v.cast<double>() - c) / r).cast<float>();
    return m;
}

Cloud surface_sample(const Mesh& mesh, size_t n, uint64_t seed) {
    std::mt19937_64 rng(seed);
    return sample_surface_uniform(mesh, n, rng, false);
}

// A 2 x 1 rectangle (u, v) folded along u = 1 into a V of opening angle 20 degrees: sheet A is
// z = 0, sheet B rises back over it. Folding is an isometry and the rectangle is convex, so the
// geodesic distance is the distance of the unfolded (u, v) coordinates.
constexpr double kFold = 20.0 * M_PI / 180.0;
Vec3d fold(double u, double v) {
    if (u <= 1) return {u, v, 0};
    const double t = u - 1;
    return {1 - t * std::cos(kFold), v, t * std::sin(kFold)};
}
Mesh folded_strip(int k) {
    Mesh m;
    for (int i = 0; i <= 2 * k; ++i)
        for (int j = 0; j <= k; ++j)
            m.vertices.push_back(fold(double(i) / k, double(j) / k).cast<float>());
    auto id = [&](int i, int j) { return i * (k + 1) + j; };
    for (int i = 0; i < 2 * k; ++i)
        for (int j = 0; j < k; ++j) {
            m.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
            m.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
        }
    return m;
}
double unfolded_u(const Vec3d& x, bool sheet_b) {
    return sheet_b ? 1 + x.z() / std::sin(kFold) : x.x();
}

TEST(NucGeodesic, AgreesWithNucOnTheSphereForSmallP) {
    const Mesh sphere = unit_mesh("sphere");
    const Cloud pred = surface_sample(sphere, 20000, 3);
    for (double p : {0.002, 0.006}) {
        SCOPED_TRACE(p);
        const MetricRun euc = run("nuc", pred, sphere, p, 300, 7);
        const MetricRun geo = run("nuc_geodesic", pred, sphere, p, 300, 7);
        ASSERT_GT(euc.value, 0);
        // Measured (20000 points, D = 300, seed 7): NUC -0.77 % (p = 0.002) and -0.23 %
        // (p = 0.006) against nuc; mean density -0.27 % and -0.55 %. The mesh is a 320-face
        // polyhedron, flat faces with edges 0.28-0.33 long and dihedral turns of 6.8-12.9 degrees,
        // r = 0.089 / 0.153: geodesic and chord agree inside a face, and across an edge of turn
        // theta the chord is shorter by up to theta^2 / 8 = 0.63 %, so at most the points of an
        // annulus of relative width ~0.63 % (~1.3 % of a disk) can drop out. Tolerances: 1.5 % on
        // the mean density (that bound), 3 % on NUC (4x the largest measured; one point moved in
        // every disk would shift NUC by several percent).
        EXPECT_NEAR(geo.value, euc.value, 0.03 * euc.value);
        EXPECT_LE(geo.stats.at("sum"), euc.stats.at("sum"));
        EXPECT_NEAR(geo.stats.at("sum"), euc.stats.at("sum"), 0.015 * euc.stats.at("sum"));
    }
}

TEST(NucGeodesic, NeverCountsMoreThanNucInTheSameDisk) {
    // disks = 1 makes the pool stats one disk's density; both metrics draw the same centre.
    const Mesh fandisk = unit_mesh("fandisk");  // sharp creases: geodesic and chord differ
    const size_t n = 20000;
    const int seeds = 24;
    const Cloud pred = surface_sample(fandisk, n, 5);
    const double p = 0.01;
    // One cache per metric: the projection onto the mesh is computed by each on its own, so a
    // fault in the shared work cannot cancel out.
    const auto geo_cache = make_metric_cache(), euc_cache = make_metric_cache();
    long fewer = 0, total_geo = 0, total_euc = 0;  // measured: 21 fewer, 4762 vs 5337 points
    for (uint64_t seed = 0; seed < static_cast<uint64_t>(seeds); ++seed) {
        SCOPED_TRACE(seed);
        const long geo =
            one_disk_count(run("nuc_geodesic", pred, fandisk, p, 1, seed, 1, geo_cache), n, p);
        const long euc = one_disk_count(run("nuc", pred, fandisk, p, 1, seed, 1, euc_cache), n, p);
        EXPECT_LE(geo, euc);
        EXPECT_GT(geo, 0);  // the centre's own neighbourhood is always reached
        fewer += geo < euc;
        total_geo += geo, total_euc += euc;
    }
    EXPECT_GT(fewer, seeds / 4) << "the creases should cut some disks";
    EXPECT_GT(total_geo, 0.8 * static_cast<double>(total_euc));  // most of each disk agrees
    // A geodesic disk on a piecewise-flat surface has area pi r^2 = p A away from vertices of
    // non-zero angle defect, so the mean count is N p (measured 0.992 N p, Poisson noise ~1.4 %);
    // the Euclidean ball holds more surface (1.11 N p).
    EXPECT_NEAR(static_cast<double>(total_geo) / (seeds * static_cast<double>(n) * p), 1.0, 0.05);
}

TEST(NucGeodesic, FoldedStripCountsByTheUnfoldedDistance) {
    const Mesh strip = folded_strip(8);  // area 2, sheet A = triangles [0, 128)
    const size_t n = 4000;
    Cloud pred;
    std::vector<std::array<double, 2>> uv;
    std::mt19937_64 rng(9);
    for (size_t i = 0; i < n; ++i) {
        const double u = 2 * uniform01(rng), v = uniform01(rng);
        uv.push_back({u, v});
        pred.points.push_back(fold(u, v).cast<float>());
    }
    const double p = 0.01, r = disk_radius(strip, p), band = 1e-5;
    ASSERT_NEAR(strip.area(), 2.0, 1e-5);
    int crossing = 0;
    const auto cache = make_metric_cache();
    for (uint64_t seed = 0; seed < 60; ++seed) {
        SCOPED_TRACE(seed);
        int32_t tri = -1;
        const Vec3d c = one_disk_centre(strip, seed, &tri);
        const double cu = unfolded_u(c, tri >= 128), cv = c.y();
        long lo = 0, hi = 0;
        for (const auto& [u, v] : uv) {
            const double d = std::hypot(u - cu, v - cv);
            lo += d <= r - band, hi += d <= r + band;
        }
        const long geo =
            one_disk_count(run("nuc_geodesic", pred, strip, p, 1, seed, 1, cache), n, p);
        const long euc = one_disk_count(run("nuc", pred, strip, p, 1, seed, 1, cache), n, p);
        EXPECT_GE(geo, lo);
        EXPECT_LE(geo, hi);
        crossing += euc > hi;
    }
    EXPECT_GT(crossing, 3) << "no centre near the fold: the case does not tell the two apart";
}

TEST(NucGeodesic, NeverCountsTheOtherComponent) {
    // Two unit squares 0.02 apart (z = 0 and z = 0.02), not connected; r = 0.08 > the gap.
    Mesh two;
    two.vertices = {Vec3f(0, 0, 0),     Vec3f(1, 0, 0),     Vec3f(1, 1, 0),     Vec3f(0, 1, 0),
                    Vec3f(0, 0, 0.02f), Vec3f(1, 0, 0.02f), Vec3f(1, 1, 0.02f), Vec3f(0, 1, 0.02f)};
    two.triangles = {{0, 1, 2}, {0, 2, 3}, {4, 5, 6}, {4, 6, 7}};
    const size_t n = 4000;
    Cloud pred;
    std::mt19937_64 rng(4);
    for (size_t i = 0; i < n; ++i)
        pred.points.emplace_back(static_cast<float>(uniform01(rng)),
                                 static_cast<float>(uniform01(rng)), i % 2 ? 0.02f : 0.f);
    const double p = 0.01, r = disk_radius(two, p), band = 1e-5;
    int across = 0;
    for (uint64_t seed = 0; seed < 20; ++seed) {
        SCOPED_TRACE(seed);
        int32_t tri = -1;
        const Vec3d c = one_disk_centre(two, seed, &tri);
        const float z = tri >= 2 ? 0.02f : 0.f;
        long lo = 0, hi = 0, other = 0;
        for (const auto& q : pred.points) {
            const double d = (q.cast<double>() - c).norm();
            if (q.z() == z)
                lo += d <= r - band, hi += d <= r + band;  // flat: geodesic = Euclidean
            else
                other += d <= r;
        }
        const long geo = one_disk_count(run("nuc_geodesic", pred, two, p, 1, seed), n, p);
        EXPECT_GE(geo, lo);
        EXPECT_LE(geo, hi);
        across += other > 0;
    }
    EXPECT_GT(across, 10) << "the other square is not within r: the case tests nothing";
}

TEST(NucGeodesic, TriangleSoupIsOneSurface) {
    // The sphere with three vertices of its own per triangle (as STL-derived meshes are): the same
    // triangles and areas, so the same centres; coincident vertices join the faces again.
    const Mesh sphere = unit_mesh("sphere");
    Mesh soup;
    for (const auto& t : sphere.triangles) {
        const auto b = static_cast<int32_t>(soup.vertices.size());
        for (int k = 0; k < 3; ++k) soup.vertices.push_back(sphere.vertices[t[k]]);
        soup.triangles.push_back({b, b + 1, b + 2});
    }
    const Cloud pred = surface_sample(sphere, 5000, 21);
    const MetricRun a = run("nuc_geodesic", pred, sphere, 0.006, 300, 4);
    const MetricRun b = run("nuc_geodesic", pred, soup, 0.006, 300, 4);
    EXPECT_NEAR(b.value, a.value, 1e-12);
    EXPECT_NEAR(b.stats.at("sum"), a.stats.at("sum"), 1e-9);
}

TEST(NucGeodesic, DeterministicForTheSameSeedWhateverTheThreads) {
    const Mesh sphere = unit_mesh("sphere");
    const Cloud pred = surface_sample(sphere, 5000, 8);
    const MetricRun a = run("nuc_geodesic", pred, sphere, 0.004, 300, 11, 1);
    const MetricRun b = run("nuc_geodesic", pred, sphere, 0.004, 300, 11, 1);
    const MetricRun c = run("nuc_geodesic", pred, sphere, 0.004, 300, 11, 3);
    const MetricRun d = run("nuc_geodesic", pred, sphere, 0.004, 300, 12, 1);
    EXPECT_EQ(a.value, b.value);
    EXPECT_EQ(a.value, c.value);
    EXPECT_EQ(a.stats, c.stats);
    EXPECT_NE(a.value, d.value);
}

TEST(NucGeodesic, ErrorsWithoutMeshOrPoints) {
    const MetricInfo* m = Registry::get().metric("nuc_geodesic");
    ASSERT_NE(m, nullptr);
    const Params params = resolve_params(m->params, {{"disks", 10}}, "t");
    const Mesh sphere = unit_mesh("sphere");
    const Cloud pred = surface_sample(sphere, 100, 1), empty;
    MetricInput in;
    in.pred = &pred;
    EXPECT_THROW(m->compute(in, params), Error);  // no mesh
    in.mesh = &sphere, in.pred = &empty;
    EXPECT_THROW(m->compute(in, params), Error);  // empty P
    in.pred = nullptr;
    EXPECT_THROW(m->compute(in, params), Error);  // no P
    Mesh no_faces;
    no_faces.vertices = sphere.vertices;
    in.pred = &pred, in.mesh = &no_faces;
    EXPECT_THROW(m->compute(in, params), Error);
    EXPECT_THROW(resolve_params(m->params, {{"p", 0.0}}, "t"), Error);
    EXPECT_THROW(resolve_params(m->params, {{"disks", 0}}, "t"), Error);
}

}  // namespace
}  // namespace pcb
