// SOR family: the grid kNN kernel against its brute-force twin (bit for bit), `sor` against PCL
// (identical kept sets), the Open3D mapping nb_neighbors = k + 1, `fcsor` against a brute-force
// twin of Algorithm 1, optional fields, and the errors.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include "core/error.hpp"
#include "core/random.hpp"
#include "core/registry.hpp"
#include "kernels/sor/sor_kernel.hpp"

namespace pcb {
namespace {

// Unit-sphere shell with Gaussian noise (sigma per coordinate), uniform outliers in the cube
// [-1.1, 1.1]^3, and `dup_groups` groups of 60 exact copies of a shell point. Intensity = index
// (tracks points through filters); normals and colours when `fields`.
Cloud noisy_shell(size_t shell, size_t outliers, uint64_t seed, size_t dup_groups = 0,
                  bool fields = true, double sigma = 0.01) {
    std::mt19937_64 rng(seed);
    Cloud c;
    for (size_t i = 0; i < shell; ++i) {
        Vec3d dir(normal01(rng), normal01(rng), normal01(rng));
        dir.normalize();
        const Vec3d noise(normal01(rng), normal01(rng), normal01(rng));
        c.points.push_back((dir + sigma * noise).cast<float>());
        c.normals.push_back(dir.cast<float>());
    }
    for (size_t i = 0; i < outliers; ++i) {
        const Vec3d p(uniform01(rng), uniform01(rng), uniform01(rng));
        c.points.push_back(((p.array() - 0.5) * 2.2).matrix().cast<float>());
        c.normals.push_back(Vec3f::UnitZ());
    }
    for (size_t g = 0; g < dup_groups; ++g)
        for (size_t j = 0, src = uniform_index(rng, shell); j < 60; ++j)
            c.points.push_back(c.points[src]), c.normals.push_back(c.normals[src]);
    for (size_t i = 0; i < c.size(); ++i) {
        c.intensity.push_back(static_cast<float>(i));
        c.colors.push_back(Rgb8{static_cast<uint8_t>(i), static_cast<uint8_t>(i >> 8), 3});
    }
    if (!fields) c.normals.clear(), c.colors.clear();
    return c;
}

// n x n lattice in z = 0 (step 0.01 m): many exactly equal distances and mean distances.
Cloud lattice(int n) {
    Cloud c;
    for (int i = 0; i < n * n; ++i) {
        c.points.emplace_back(0.01f * static_cast<float>(i % n), 0.01f * static_cast<float>(i / n),
                              0.f);
        c.intensity.push_back(static_cast<float>(i));
    }
    return c;
}

// PCL's d_i by brute force: every squared distance as FLANN computes it, sorted, the first
// dropped, sqrt(double) summed in ascending order.
std::vector<float> brute_d(const std::vector<Vec3f>& pts, int k) {
    std::vector<float> d(pts.size(), 0.f), sq;
    for (size_t i = 0; i < pts.size(); ++i) {
        if (!pts[i].allFinite()) continue;
        sq.clear();
        for (const auto& p : pts) {
            if (!p.allFinite()) continue;
            const float dx = pts[i].x() - p.x(), dy = pts[i].y() - p.y(), dz = pts[i].z() - p.z();
            sq.push_back((dx * dx + dy * dy) + dz * dz);
        }
        std::sort(sq.begin(), sq.end());
        double sum = 0;
        for (int j = 1; j <= k; ++j) sum += std::sqrt(static_cast<double>(sq[j]));
        d[i] = static_cast<float>(sum / k);
    }
    return d;
}

Cloud run(const std::string& method, const Cloud& in, const json& params, int threads = 1,
          Context* out_ctx = nullptr) {
    const MethodInfo* info = Registry::get().method(method);
    EXPECT_NE(info, nullptr) << method;
    Context ctx{7, threads};
    Cloud out =
        info->make_cloud_stage(resolve_params(info->params, params, method))->apply(in, ctx);
    if (out_ctx) *out_ctx = ctx;
    return out;
}

std::vector<size_t> kept_indices(const Cloud& out) {
    std::vector<size_t> idx;
    for (float v : out.intensity) idx.push_back(static_cast<size_t>(v));
    return idx;
}

size_t mismatches(const std::vector<float>& a, const std::vector<float>& b) {
    size_t n = 0;
    for (size_t i = 0; i < a.size(); ++i) n += a[i] != b[i];
    return n + (a.size() > b.size() ? a.size() - b.size() : b.size() - a.size());
}

TEST(SorKernel, MatchesBruteForceTwinBitForBit) {
    Cloud with_nan = noisy_shell(1500, 40, 3);
    with_nan.points[17] = Vec3f(std::numeric_limits<float>::quiet_NaN(), 0.f, 0.f);
    Cloud line;  // 1-D, uneven spacing
    for (int i = 0; i < 800; ++i) line.points.emplace_back(0.001f * i * i / 800.f, 0.5f, -2.f);
    Cloud far = noisy_shell(2000, 0, 16), same, volume = noisy_shell(0, 2500, 17);
    far.points.emplace_back(1e4f, 0.f, 0.f);  // one stray point stretches the box
    same.points.assign(120, Vec3f(0.5f, -1.f, 2.f));
    const std::map<std::string, Cloud> clouds = {{"shell", noisy_shell(3000, 80, 1)},
                                                 {"duplicates", noisy_shell(1500, 30, 2, 4)},
                                                 {"lattice", lattice(45)},
                                                 {"nan", with_nan},
                                                 {"line", line},
                                                 {"nine", lattice(3)},
                                                 {"far", far},
                                                 {"identical", same},
                                                 {"volume", volume}};
    for (const auto& [name, cloud] : clouds)
        for (int k : {1, 7, 50, static_cast<int>(sor::count_finite(cloud.points)) - 1}) {
            if (static_cast<size_t>(k) >= sor::count_finite(cloud.points)) continue;
            if (k > 50 && cloud.size() > 1000) continue;  // k = N - 1: small clouds only
            const auto brute = brute_d(cloud.points, k);
            for (int threads : {1, 3}) {
                SCOPED_TRACE(name + " k=" + std::to_string(k) + " t=" + std::to_string(threads));
                EXPECT_EQ(mismatches(sor::mean_knn_distances(cloud.points, k, threads), brute), 0u);
            }
        }
}

TEST(SorKernel, OnlyFlaggedPointsAreComputed) {
    const Cloud c = noisy_shell(2000, 50, 4);
    std::vector<uint8_t> only(c.size(), 0);
    for (size_t i = 0; i < c.size(); i += 7) only[i] = 1;
    const auto d = sor::mean_knn_distances(c.points, 20, 2, &only), full = brute_d(c.points, 20);
    for (size_t i = 0; i < c.size(); ++i) ASSERT_EQ(d[i], only[i] ? full[i] : 0.f) << i;
}

TEST(SorKernel, ThreadCountDoesNotChangeDistances) {
    const Cloud c = noisy_shell(40000, 800, 5, 3);
    const auto one = sor::mean_knn_distances(c.points, 50, 1);
    EXPECT_EQ(one, sor::mean_knn_distances(c.points, 50, 2));
    EXPECT_EQ(one, sor::mean_knn_distances(c.points, 50, 5));
}

TEST(Sor, KeptSetEqualsPcl) {
    Cloud with_nan = noisy_shell(4000, 100, 6);
    with_nan.points[5].z() = std::numeric_limits<float>::infinity();
    const std::map<std::string, Cloud> clouds = {{"shell", noisy_shell(30000, 600, 7)},
                                                 {"duplicates", noisy_shell(8000, 160, 8, 6)},
                                                 {"lattice", lattice(60)},
                                                 {"nan", with_nan}};
    for (const auto& [name, cloud] : clouds)
        for (int k : {5, 50})
            for (double std_mul : {1.0, 0.2, -0.5, 2.5}) {
                SCOPED_TRACE(name + " k=" + std::to_string(k) +
                             " std_mul=" + std::to_string(std_mul));
                const json p = {{"k", k}, {"std_mul", std_mul}};
                const auto ours = kept_indices(run("sor", cloud, p, 2));
                EXPECT_EQ(ours, kept_indices(run("sor_pcl", cloud, p)));
                EXPECT_LT(ours.size(), cloud.size() + (name == "lattice" ? 1 : 0));
            }
}

// Four corners of a square, k = 1: every d = 1, std 0, threshold = mean = 1. PCL removes
// d > threshold (keeps all); Open3D keeps avg < threshold (keeps none).
TEST(Sor, PointsOnTheThresholdAreKeptAsInPcl) {
    const Cloud square = lattice(2);
    const json p = {{"k", 1}, {"std_mul", 1.0}};
    EXPECT_EQ(run("sor", square, p).size(), 4u);
    EXPECT_EQ(run("sor_pcl", square, p).size(), 4u);
    EXPECT_EQ(run("sor_open3d", square, p).size(), 0u);
}

// On a shell without outliers the mean distances vary smoothly, so many points lie near the
// threshold and the kept set shows which k Open3D was given.
TEST(SorOpen3d, NbNeighborsKPlusOneGivesSorsKeptSet) {
    for (size_t outliers : {size_t{0}, size_t{600}}) {
        const Cloud c = noisy_shell(30000, outliers, 9);
        for (int k : {10, 50}) {
            SCOPED_TRACE("outliers " + std::to_string(outliers) + " k " + std::to_string(k));
            const json p = {{"k", k}, {"std_mul", 1.0}};
            const auto ours = kept_indices(run("sor", c, p));
            EXPECT_EQ(kept_indices(run("sor_open3d", c, p, 2)), ours);
            if (outliers > 0) continue;
            // nb_neighbors = k (the point itself counted as one of the k) is another filter.
            const auto off_by_one = kept_indices(run("sor_open3d", c, {{"k", k - 1}}));
            EXPECT_NE(off_by_one, ours);
        }
    }
}

// A point with k or more exact copies has d = 0: PCL keeps it, Open3D drops it (avg > 0).
TEST(SorOpen3d, DropsPointsWhoseNeighboursAreAllDuplicates) {
    const Cloud c = noisy_shell(5000, 100, 10, 2);  // two groups of 60 copies
    const json p = {{"k", 50}, {"std_mul", 1.0}};
    const auto ours = kept_indices(run("sor", c, p)), o3d = kept_indices(run("sor_open3d", c, p));
    size_t copies_kept_by_sor = 0;
    for (size_t i : ours) copies_kept_by_sor += i >= 5100;
    EXPECT_EQ(copies_kept_by_sor, 120u);
    for (size_t i : o3d) EXPECT_LT(i, 5100u);
}

TEST(Sor, EveryPeerKeepsOptionalFieldsOfKeptPoints) {
    for (const char* method : {"sor", "sor_pcl", "sor_open3d", "fcsor"})
        for (bool fields : {false, true}) {
            SCOPED_TRACE(std::string(method) + (fields ? " with fields" : " bare"));
            const Cloud in = noisy_shell(3000, 100, 11, 0, fields);
            const Cloud out = run(method, in, json::object());
            EXPECT_NO_THROW(out.check());
            EXPECT_EQ(out.has_normals(), fields);
            EXPECT_EQ(out.has_colors(), fields);
            ASSERT_TRUE(out.has_intensity());
            ASSERT_LT(out.size(), in.size());
            const auto idx = kept_indices(out);
            EXPECT_TRUE(std::is_sorted(idx.begin(), idx.end()));  // input order
            for (size_t j = 0; j < idx.size(); ++j) {
                ASSERT_EQ(out.points[j], in.points[idx[j]]);
                if (!fields) continue;
                ASSERT_EQ(out.normals[j], in.normals[idx[j]]);
                ASSERT_EQ(out.colors[j], in.colors[idx[j]]);
            }
        }
}

TEST(Sor, BadInputsRaiseErrorsNamingTheMethod) {
    const Cloud small = noisy_shell(30, 0, 12);
    for (const std::string method : {"sor", "sor_pcl", "sor_open3d", "fcsor"}) {
        for (const auto& [cloud, k, what] :
             {std::tuple{Cloud{}, 5, "empty"}, std::tuple{small, 30, "k = 30"},
              std::tuple{small, 31, "lower k"}}) {
            try {
                run(method, cloud, {{"k", k}});
                ADD_FAILURE() << method << " accepted " << what;
            } catch (const Error& e) {
                EXPECT_NE(std::string(e.what()).find(method + ":"), std::string::npos) << e.what();
                EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
            }
        }
        EXPECT_EQ(run(method, small, {{"k", 29}}).size() > 0, true) << method;
    }
}

// Algorithm 1 as we read it (fcsor.cpp), by brute force.
std::vector<size_t> brute_fcsor(const Cloud& c, const std::vector<float>& d, int n, double mu,
                                bool two_sided) {
    Eigen::AlignedBox3d box;
    for (const auto& p : c.points) box.extend(p.cast<double>());
    const Vec3d len = box.sizes() / n;
    std::vector<int> cell(c.size());
    std::map<int, int> count;
    for (size_t i = 0; i < c.size(); ++i) {
        const Vec3d t = (c.points[i].cast<double>() - box.min()).cwiseQuotient(len);
        cell[i] = std::min(int(t.x()), n - 1) +
                  n * (std::min(int(t.y()), n - 1) + n * std::min(int(t.z()), n - 1));
        ++count[cell[i]];
    }
    const double average = double(c.size()) / double(count.size());
    std::vector<double> dc;
    for (size_t i = 0; i < c.size(); ++i)
        if (count[cell[i]] < average) dc.push_back(d[i]);
    double mean = 0, var = 0;  // summed in input order, then divided, as fcsor does
    for (double v : dc) mean += v;
    mean /= double(dc.size());
    for (double v : dc) var += (v - mean) * (v - mean);
    const double sigma = std::sqrt(var / double(dc.size()));
    const double lo = mean - mu * sigma, hi = mean + mu * sigma;
    std::vector<size_t> kept;
    for (size_t i = 0; i < c.size(); ++i)
        if (count[cell[i]] >= average || (d[i] <= hi && (!two_sided || d[i] >= lo)))
            kept.push_back(i);
    return kept;
}

TEST(Fcsor, MatchesBruteForceTwinOfAlgorithm1) {
    const Cloud c = noisy_shell(4000, 400, 13);
    const auto d = brute_d(c.points, 20);
    for (const char* band : {"two_sided", "upper"})
        for (int n : {2, 5, 10}) {
            SCOPED_TRACE(std::string(band) + " clusters=" + std::to_string(n));
            Context ctx;
            const json p = {{"clusters", n}, {"k", 20}, {"std_mul", 1.0}, {"band", band}};
            const auto kept = kept_indices(run("fcsor", c, p, 2, &ctx));
            EXPECT_EQ(kept, brute_fcsor(c, d, n, 1.0, std::string(band) == "two_sided"));
            EXPECT_GT(ctx.counts.at("clusters_checked"), 0);
            EXPECT_LT(ctx.counts.at("points_checked"), static_cast<double>(c.size()));
        }
}

TEST(Fcsor, OneClusterChecksNothing) {
    const Cloud c = noisy_shell(2000, 100, 14);
    Context ctx;
    EXPECT_EQ(run("fcsor", c, {{"clusters", 1}}, 1, &ctx).size(), c.size());
    EXPECT_EQ(ctx.counts.at("clusters"), 1);
    EXPECT_EQ(ctx.counts.at("points_checked"), 0);
}

// FCSOR with SOR's one-sided cut decides like full SOR on most points of a noisy shell, and
// removes mostly outliers (indices >= shell).
TEST(Fcsor, UpperBandAgreesWithSorOnMostPoints) {
    const size_t shell = 60000, outliers = 1200;
    const Cloud c = noisy_shell(shell, outliers, 15);
    const json p = {{"k", 50}, {"std_mul", 1.0}};
    const auto sor_kept = kept_indices(run("sor", c, p));
    const auto fc_kept = kept_indices(run("fcsor", c, {{"band", "upper"}, {"k", 50}}));
    std::vector<uint8_t> a(c.size(), 0), b(c.size(), 0);
    for (size_t i : sor_kept) a[i] = 1;
    for (size_t i : fc_kept) b[i] = 1;
    size_t agree = 0, outliers_removed = 0;
    for (size_t i = 0; i < c.size(); ++i)
        agree += a[i] == b[i], outliers_removed += i >= shell && !b[i];
    EXPECT_GT(static_cast<double>(agree) / c.size(), 0.95);
    EXPECT_GT(outliers_removed, outliers / 2);
}

}  // namespace
}  // namespace pcb
