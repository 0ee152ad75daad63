// NUC (docs/metrics.md "NUC") through the registry: spread vs clustered points on the catalogue
// sphere, the density mean, an exact brute-force twin (same documented centre draw), an independent
// Monte Carlo twin on a flat square, determinism, connected components, pooling and errors.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <unordered_map>

#include "core/error.hpp"
#include "core/hash.hpp"
#include "core/random.hpp"
#include "core/registry.hpp"
#include "datasets/catalogue.hpp"
#include "datasets/sampling.hpp"
#include "metric_test_util.hpp"

namespace pcb {
namespace {

using Stats = std::map<std::string, double>;
using NucRun = test::DiskMetricRun;

// Runs the registered metric; `name` is the value name it must report (e.g. "nuc@0.002").
NucRun run_nuc(const Cloud& pred, const Mesh& mesh, double p, int disks, uint64_t seed,
               const std::string& name) {
    return test::run_disk_metric("nuc", pred, mesh, p, disks, seed, 2, nullptr, name);
}

double pop_std(const std::vector<double>& v) {
    double m = 0, s = 0;
    for (double x : v) m += x / static_cast<double>(v.size());
    for (double x : v) s += (x - m) * (x - m);
    return std::sqrt(s / static_cast<double>(v.size()));
}
double stats_mean(const Stats& s) { return s.at("sum") / s.at("n"); }
double stats_std(const Stats& s) {
    const double m = stats_mean(s);
    return std::sqrt(s.at("sumsq") / s.at("n") - m * m);
}

Mesh unit_sphere() {  // the catalogue "sphere", centred on its vertex centroid, max radius 1
    Mesh m = *catalogue_mesh("sphere");
    Vec3d c = Vec3d::Zero();
    for (const auto& v : m.vertices) c += v.cast<double>() / static_cast<double>(m.vertices.size());
    double r = 0;
    for (const auto& v : m.vertices) r = std::max(r, (v.cast<double>() - c).norm());
    for (auto& v : m.vertices) v = ((v.cast<double>() - c) / r).cast<float>();
    return m;
}

// Unit square [x0, x0+1] x [0, 1] at height z, two triangles; appended to `m`. `soup`: the
// second triangle gets its own copies of the shared diagonal vertices.
void add_square(Mesh& m, float x0, float z, bool soup = false) {
    const auto b = static_cast<int32_t>(m.vertices.size());
    for (auto [x, y] : {std::pair{0, 0}, {1, 0}, {1, 1}, {0, 1}})
        m.vertices.emplace_back(x0 + x, y, z);
    m.triangles.push_back({b, b + 1, b + 2});
    if (!soup) {
        m.triangles.push_back({b, b + 2, b + 3});
        return;
    }
    m.vertices.emplace_back(x0, 0, z), m.vertices.emplace_back(x0 + 1, 1, z);
    m.triangles.push_back({b + 4, b + 5, b + 3});
}

// k x k cell centres of the square of add_square.
Cloud grid(int k, float x0, float z) {
    Cloud c;
    for (int i = 0; i < k; ++i)
        for (int j = 0; j < k; ++j)
            c.points.emplace_back(x0 + (i + 0.5f) / k, (j + 0.5f) / static_cast<float>(k), z);
    return c;
}

Cloud sample(const Mesh& m, size_t n, uint64_t seed) {
    std::mt19937_64 rng(seed);
    return sample_surface_uniform(m, n, rng, false);
}

// Dart throwing: candidates uniform on the mesh, kept when no kept point is closer than dmin
// (a hash grid of cell dmin finds the neighbours). A Poisson-disk, blue-noise spread.
Cloud poisson_disk(const Mesh& m, double dmin, size_t candidates, uint64_t seed) {
    const Cloud cand = sample(m, candidates, seed);
    std::unordered_map<int64_t, std::vector<Vec3f>> cells;
    auto key = [&](int64_t x, int64_t y, int64_t z) {
        return (x * 73856093) ^ (y * 19349663) ^ (z * 83492791);
    };
    Cloud out;
    for (const auto& p : cand.points) {
        const Eigen::Vector3i c = (p.cast<double>() / dmin).array().floor().cast<int>();
        bool ok = true;
        for (int dx = -1; dx <= 1 && ok; ++dx)
            for (int dy = -1; dy <= 1 && ok; ++dy)
                for (int dz = -1; dz <= 1 && ok; ++dz) {
                    auto it = cells.find(key(c.x() + dx, c.y() + dy, c.z() + dz));
                    if (it == cells.end()) continue;
                    for (const auto& q : it->second) ok = ok && (p - q).norm() >= dmin;
                }
        if (!ok) continue;
        out.points.push_back(p);
        cells[key(c.x(), c.y(), c.z())].push_back(p);
    }
    return out;
}

// The documented centre draw (docs/metrics.md step 2, "from the run's seed"): the sub-stream
// derive_seed(seed, "nuc") into the area-weighted uniform sampler. This pins the stream; a
// change of it changes every recorded NUC and must bump the metric's version anyway.
Cloud metric_centres(const Mesh& m, size_t disks, uint64_t seed, std::vector<int32_t>* tri) {
    std::mt19937_64 rng(derive_seed(seed, "nuc"));
    return sample_surface_uniform(m, disks, rng, false, tri);
}

// Brute force: density of each disk = #points of the centre's component within r / (N p).
std::vector<double> brute_density(const Cloud& centres, const std::vector<int>& centre_comp,
                                  const Cloud& pts, const std::vector<int>& pt_comp, double r,
                                  double p) {
    std::vector<double> d;
    for (size_t i = 0; i < centres.size(); ++i) {
        double n = 0;
        for (size_t j = 0; j < pts.size(); ++j)
            n += pt_comp[j] == centre_comp[i] &&
                 (centres.points[i].cast<double>() - pts.points[j].cast<double>()).norm() <= r;
        d.push_back(n / (static_cast<double>(pts.size()) * p));
    }
    return d;
}

TEST(NucSphere, SpreadPointsFarBelowClustered) {
    const Mesh sphere = unit_sphere();
    const Cloud spread = poisson_disk(sphere, 0.03, 60000, 11);
    const Cloud uniform = sample(sphere, 8192, 12);
    Cloud cap;  // all points in the cap z > 0.8 (about a tenth of the surface)
    for (const auto& q : sample(sphere, 120000, 13).points)
        if (q.z() > 0.8f && cap.size() < 8192) cap.points.push_back(q);
    ASSERT_GT(spread.size(), 5000u);
    ASSERT_EQ(cap.size(), 8192u);
    for (const auto& [p, name] :
         {std::pair{0.002, "nuc@0.002"}, {0.004, "nuc@0.004"}, {0.006, "nuc@0.006"}}) {
        SCOPED_TRACE(name);
        const double s = run_nuc(spread, sphere, p, 9000, 1, name).value;
        const double u = run_nuc(uniform, sphere, p, 9000, 1, name).value;
        const double c = run_nuc(cap, sphere, p, 9000, 1, name).value;
        // Cap: density ~ 1/share inside, 0 outside, so NUC ~ sqrt(1/share - 1) ~ 3.
        EXPECT_GT(c, 2.0);
        EXPECT_LT(s, 0.1 * c);
        EXPECT_LT(s, u);  // blue noise is more uniform than white noise
        // Uniform points: n_i ~ Binomial(N, p) (a Euclidean ball cuts a sphere in a cap of area
        // exactly pi r^2 = A p), so NUC ~ sqrt((1 - p) / (N p)); the mesh is a polyhedron, so
        // allow 10%.
        EXPECT_NEAR(u, std::sqrt((1 - p) / (8192 * p)), 0.10 * std::sqrt((1 - p) / (8192 * p)));
    }
}

// sum of n_i over the disks ~ D N p: the mean density is 1 on a closed surface.
TEST(NucSphere, MeanDensityIsOneOnAClosedSurface) {
    const Mesh sphere = unit_sphere();
    const Cloud pts = sample(sphere, 8192, 21);
    const NucRun r = run_nuc(pts, sphere, 0.004, 9000, 5, "nuc@0.004");
    EXPECT_EQ(r.stats.at("n"), 9000.0);
    const double total_n = r.stats.at("sum") * 8192 * 0.004;  // sum_i n_i
    EXPECT_NEAR(total_n / (9000 * 8192 * 0.004), 1.0, 0.04);
    EXPECT_NEAR(stats_std(r.stats), r.value, 1e-9);
}

// Exact twin: same centres (the documented draw), brute-force counting of the points themselves
// (they lie on the mesh, so projection keeps them), population std.
TEST(NucTwin, BruteForceOnSphereWithTheSameCentres) {
    const Mesh sphere = unit_sphere();
    const Cloud pts = sample(sphere, 300, 31);
    for (uint64_t seed : {0u, 7u}) {
        const Cloud centres = metric_centres(sphere, 200, seed, nullptr);
        const double r = std::sqrt(sphere.area() * 0.01 / M_PI);
        const auto d = brute_density(centres, std::vector<int>(200, 0), pts,
                                     std::vector<int>(300, 0), r, 0.01);
        const NucRun run = run_nuc(pts, sphere, 0.01, 200, seed, "nuc@0.01");
        EXPECT_NEAR(run.value, pop_std(d), 1e-12);
        double sum = 0;
        for (double x : d) sum += x;
        EXPECT_NEAR(run.stats.at("sum"), sum, 1e-9);
    }
}

// Flat unit square (A = 1, projection is the identity), a k x k grid (spacing h), p = pi r^2.
// Reasoning for the deterministic bounds: the grid points' cells (h x h, tiling the square) of
// the points within r of c lie in B(c, r + delta), delta = h / sqrt(2), and the cells of points
// within r cover B(c, r - delta) n S. So for every disk
//   |B(c, r - delta) n S| <= n h^2 <= |B(c, r + delta) n S|, and density = n h^2 / (pi r^2)
// lies in [(1 - delta/r)^2 / 4, (1 + delta/r)^2] (at least a quarter disk stays in S). Every
// mean lies in that range, and (Popoviciu) NUC <= (max - min) / 2. Inside the square the
// density is within [(1-delta/r)^2, (1+delta/r)^2]; the disks cut by the border make NUC. For
// uniform centres E|B(c,r) n S| = pi r^2 - 8 r^3 / 3 + r^4 / 2 (integral of the overlap
// (1-|dx|)(1-|dy|) over the disk), the expected mean density. An independent implementation
// (own centres, exact lattice counting) must agree with the metric up to sampling error.
TEST(NucSquare, GridMatchesIndependentImplementation) {
    Mesh square;
    add_square(square, 0, 0);
    const int k = 200;
    const double p = 0.002, h = 1.0 / k, r = std::sqrt(p / M_PI), delta = h / std::sqrt(2.0);
    const Cloud g = grid(k, 0, 0);
    const NucRun run = run_nuc(g, square, p, 9000, 3, "nuc@0.002");
    const double lo = std::pow(1 - delta / r, 2) / 4, hi = std::pow(1 + delta / r, 2);
    EXPECT_LE(run.value, (hi - lo) / 2);
    EXPECT_GE(stats_mean(run.stats), lo);
    EXPECT_LE(stats_mean(run.stats), hi);
    EXPECT_LE(run.stats.at("sumsq") / run.stats.at("n"), hi * hi);
    const double expected_mean = 1 - 8 * r / (3 * M_PI) + r * r / (2 * M_PI);
    EXPECT_NEAR(stats_mean(run.stats), expected_mean, 0.01);

    std::mt19937_64 rng(987654321);  // independent: own centres, lattice counting per column
    std::vector<double> dens;
    for (int t = 0; t < 100000; ++t) {
        const double cx = uniform01(rng), cy = uniform01(rng);
        int n = 0;
        for (int i = std::max(0, int((cx - r) * k) - 1);
             i <= std::min(k - 1, int((cx + r) * k) + 1); ++i) {
            const double dx = (i + 0.5) * h - cx;
            if (dx * dx > r * r) continue;
            const double w = std::sqrt(r * r - dx * dx);
            for (int j = std::max(0, int((cy - w) * k) - 1);
                 j <= std::min(k - 1, int((cy + w) * k) + 1); ++j) {
                const double dy = (j + 0.5) * h - cy;
                n += dx * dx + dy * dy <= r * r;
            }
        }
        dens.push_back(n / (double(k) * k * p));
    }
    const double mine = pop_std(dens);
    EXPECT_NEAR(run.value, mine, 0.08 * mine);
    // Small: only the border disks deviate, and white noise on the same centres is worse.
    EXPECT_LT(run.value, 0.25);
    EXPECT_LT(run.value, run_nuc(sample(square, k * k, 4), square, p, 9000, 3, "nuc@0.002").value);
}

TEST(NucDeterminism, SameSeedSameValueOtherSeedDiffers) {
    const Mesh sphere = unit_sphere();
    const Cloud pts = sample(sphere, 2000, 41);
    const double a = run_nuc(pts, sphere, 0.004, 2000, 17, "nuc@0.004").value;
    EXPECT_EQ(a, run_nuc(pts, sphere, 0.004, 2000, 17, "nuc@0.004").value);
    EXPECT_NE(a, run_nuc(pts, sphere, 0.004, 2000, 18, "nuc@0.004").value);
    // Whatever the thread count (the projection runs in parallel).
    const MetricInfo* m = Registry::get().metric("nuc");
    MetricInput in;
    in.pred = &pts, in.mesh = &sphere, in.seed = 17, in.threads = 5;
    EXPECT_EQ(a, m->compute(in, resolve_params(m->params, {{"p", 0.004}, {"disks", 2000}}, "t"))
                     .at("nuc@0.004"));
}

// Two unit squares (component 0: triangles 0-1, component 1: triangles 2-3), far apart or
// stacked 0.005 apart (less than r, so a Euclidean disk reaches across).
TEST(NucComponents, PointsOnTheOtherComponentAreNeverCounted) {
    for (const bool stacked : {false, true}) {
        SCOPED_TRACE(stacked ? "stacked" : "far apart");
        const float x2 = stacked ? 0.f : 10.f, z2 = stacked ? 0.005f : 0.f;
        Mesh m;
        add_square(m, 0, 0), add_square(m, x2, z2);
        const double p = 0.002, r = std::sqrt(2 * p / M_PI);
        ASSERT_GT(r, 0.005);
        const Cloud g1 = grid(60, 0, 0), g2 = grid(40, x2, z2);
        Cloud both = g1;
        both.points.insert(both.points.end(), g2.points.begin(), g2.points.end());
        const NucRun a = run_nuc(g1, m, p, 3000, 9, "nuc@0.002");
        const NucRun b = run_nuc(both, m, p, 3000, 9, "nuc@0.002");
        const NucRun c = run_nuc(g2, m, p, 3000, 9, "nuc@0.002");
        // Exact twin with the same centres: disks on square 2 have density 0 in run a.
        std::vector<int32_t> tri;
        const Cloud centres = metric_centres(m, 3000, 9, &tri);
        std::vector<int> comp;
        for (int32_t t : tri) comp.push_back(t >= 2);
        const auto d = brute_density(centres, comp, g1, std::vector<int>(g1.size(), 0), r, p);
        for (size_t i = 0; i < d.size(); ++i)
            if (comp[i] == 1) {
                ASSERT_EQ(d[i], 0.0) << "disk " << i;
            }
        EXPECT_NEAR(a.value, pop_std(d), 1e-12);
        EXPECT_GT(a.value, 0.8);  // ~half the disks at ~2, half at 0
        // Adding points on square 2 changes only square 2's disks: per disk n_b = n_a + n_c
        // with n_a n_c = 0, so the sums of n and of n^2 add (density = n / (N p)).
        const double na = g1.size() * p, nb = both.size() * p, nc = g2.size() * p;
        EXPECT_NEAR(b.stats.at("sum") * nb, a.stats.at("sum") * na + c.stats.at("sum") * nc, 1e-6);
        EXPECT_NEAR(b.stats.at("sumsq") * nb * nb,
                    a.stats.at("sumsq") * na * na + c.stats.at("sumsq") * nc * nc, 1e-6);
    }
}

// A mesh whose triangles do not share vertex indices but whose vertices coincide (a triangle
// soup, as STL-derived or per-face-vertex PLY meshes are) is one surface: the diagonal of the
// square is reachable from both triangles. Same triangles and areas -> the same centres.
TEST(NucComponents, CoincidentVerticesAreOneSurface) {
    Mesh shared, soup;
    add_square(shared, 0, 0), add_square(soup, 0, 0, true);
    const Cloud g = grid(100, 0, 0);
    const NucRun a = run_nuc(g, shared, 0.004, 3000, 2, "nuc@0.004");
    const NucRun b = run_nuc(g, soup, 0.004, 3000, 2, "nuc@0.004");
    EXPECT_NEAR(b.value, a.value, 1e-12) << "the soup square is split at its diagonal";
    EXPECT_NEAR(b.stats.at("sum"), a.stats.at("sum"), 1e-9);
}

TEST(NucPooled, PoolStdIsPopulationStdOfAllDensities) {
    const Mesh sphere = unit_sphere();
    const Cloud p1 = sample(sphere, 300, 51), p2 = poisson_disk(sphere, 0.15, 3000, 52);
    const double p = 0.01, r = std::sqrt(sphere.area() * p / M_PI);
    const NucRun a = run_nuc(p1, sphere, p, 200, 1, "nuc@0.01");
    const NucRun b = run_nuc(p2, sphere, p, 300, 2, "nuc@0.01");
    const MetricOutput* out = Registry::get().output_for("nuc@0.01");
    ASSERT_NE(out, nullptr);
    ASSERT_TRUE(out->pool);
    const double pooled = out->pool({a.stats, b.stats});
    // sqrt(E[x^2] - E[x]^2) over both runs' disks, from the stats.
    const double n = a.stats.at("n") + b.stats.at("n");
    const double m = (a.stats.at("sum") + b.stats.at("sum")) / n;
    EXPECT_NEAR(pooled, std::sqrt((a.stats.at("sumsq") + b.stats.at("sumsq")) / n - m * m), 1e-12);
    // ... and from the densities themselves (brute twin, same centres), concatenated.
    auto da = brute_density(metric_centres(sphere, 200, 1, nullptr), std::vector<int>(200, 0), p1,
                            std::vector<int>(p1.size(), 0), r, p);
    const auto db = brute_density(metric_centres(sphere, 300, 2, nullptr), std::vector<int>(300, 0),
                                  p2, std::vector<int>(p2.size(), 0), r, p);
    da.insert(da.end(), db.begin(), db.end());
    EXPECT_NEAR(pooled, pop_std(da), 1e-9);
    // Means near 1 for both: the pooled value lies near [min, max] of the two.
    EXPECT_GE(pooled, std::min(a.value, b.value) - 1e-12);
    EXPECT_LE(pooled, std::max(a.value, b.value) + 0.05);
}

TEST(NucErrors, MissingOrEmptyInputsThrow) {
    const MetricInfo* m = Registry::get().metric("nuc");
    ASSERT_NE(m, nullptr);
    const Params params = resolve_params(m->params, json::object(), "t");
    Mesh square, no_faces;
    add_square(square, 0, 0);
    no_faces.vertices = square.vertices;
    const Cloud pts = grid(10, 0, 0), empty;
    MetricInput in;
    in.pred = &pts;
    EXPECT_THROW(m->compute(in, params), Error);  // no mesh
    in.mesh = &no_faces;
    EXPECT_THROW(m->compute(in, params), Error);
    in.mesh = &square, in.pred = &empty;
    EXPECT_THROW(m->compute(in, params), Error);
    in.pred = nullptr;
    EXPECT_THROW(m->compute(in, params), Error);
}

}  // namespace
}  // namespace pcb
