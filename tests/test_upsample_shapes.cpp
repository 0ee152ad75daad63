// upsample_shapes generator (docs/protocols.md B): exact counts, input ⊂ gt when noise-free, noise
// statistics, exact outlier count inside the enlarged box, gt on the normalised mesh, normals,
// seeded determinism, parameter checks, and the default shapes all load.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <set>

#include "core/error.hpp"
#include "core/mesh_bvh.hpp"
#include "core/registry.hpp"
#include "datasets/catalogue.hpp"

namespace pcb {
namespace {

const DatasetInfo& info() {
    const DatasetInfo* d = Registry::get().dataset("upsample_shapes");
    EXPECT_NE(d, nullptr);
    return *d;
}

Params params(const json& given) { return resolve_params(info().params, given, "t"); }

using Key = std::array<float, 3>;
Key key(const Vec3f& p) { return {p.x(), p.y(), p.z()}; }

TEST(UpsampleShapes, DefaultShapesAllLoad) {
    const auto items = info().items(params(json::object()));
    EXPECT_EQ(items.front(), "blade");
    EXPECT_EQ(items[1], "turbine");
    for (const char* shape : {"camel", "cow", "elephant", "fandisk", "armadillo", "bunny00"})
        EXPECT_NE(std::find(items.begin(), items.end(), shape), items.end()) << shape;
    for (const auto& s : items) {
        SCOPED_TRACE(s);
        const auto mesh = catalogue_mesh(s);
        EXPECT_GT(mesh->triangles.size(), 100u);
        EXPECT_GT(mesh->area(), 0.0);
    }
}

TEST(UpsampleShapes, CountsSubsetNormalsAndSurface) {
    const Params p = params({{"shapes", "fandisk, cow"}, {"gt_points", 3000}, {"ratio", 4}});
    EXPECT_EQ(info().items(p), (std::vector<std::string>{"fandisk", "cow"}));
    const DatasetItem a = info().make(p, "cow", 7);
    EXPECT_EQ(a.id, "cow");
    ASSERT_EQ(a.gt.size(), 3000u);
    ASSERT_EQ(a.gt.normals.size(), 3000u);
    ASSERT_EQ(a.input.size(), 750u);
    EXPECT_FALSE(a.input.has_normals());
    ASSERT_TRUE(a.mesh);
    // The mesh is normalised to the unit sphere.
    double max_r = 0;
    for (const auto& v : a.mesh->vertices) max_r = std::max(max_r, v.cast<double>().norm());
    EXPECT_NEAR(max_r, 1.0, 1e-6);
    // gt lies on it, with its triangles' unit normals.
    const MeshBvh bvh(*a.mesh);
    const auto sp = closest_points(bvh, a.gt.points);
    for (size_t i = 0; i < sp.size(); ++i) {
        ASSERT_LT(sp[i].dist, 1e-6) << i;
        ASSERT_NEAR(a.gt.normals[i].norm(), 1.0f, 1e-5f);
    }
    // Noise-free input: distinct gt points.
    std::map<Key, size_t> gt_index;
    for (size_t i = 0; i < a.gt.size(); ++i) gt_index[key(a.gt.points[i])] = i;
    std::set<size_t> used;
    for (const auto& q : a.input.points) {
        const auto it = gt_index.find(key(q));
        ASSERT_NE(it, gt_index.end());
        EXPECT_TRUE(used.insert(it->second).second) << "drawn twice";
    }
    // With `normals` the input carries the gt normals of its points.
    const Params pn = params({{"shapes", "cow"}, {"gt_points", 3000}, {"normals", true}});
    const DatasetItem b = info().make(pn, "cow", 7);
    ASSERT_EQ(b.input.normals.size(), b.input.size());
    EXPECT_EQ(b.gt.points, a.gt.points);  // the same seed, the same gt
    for (size_t i = 0; i < b.input.size(); ++i) {
        const size_t g = gt_index.at(key(b.input.points[i]));
        ASSERT_EQ(b.input.normals[i], a.gt.normals[g]);
    }
    // A ratio that does not divide: floor.
    const Params odd = params({{"shapes", "cow"}, {"gt_points", 1001}, {"ratio", 4}});
    EXPECT_EQ(info().make(odd, "cow", 1).input.size(), 250u);
}

TEST(UpsampleShapes, NoiseHasTheRequestedSigma) {
    const double sigma = 0.01;
    const json base = {{"shapes", "fandisk"}, {"gt_points", 8192}, {"ratio", 2}};
    json noisy = base;
    noisy["noise_sigma"] = sigma;
    const DatasetItem clean = info().make(params(base), "fandisk", 3);
    const DatasetItem n = info().make(params(noisy), "fandisk", 3);
    EXPECT_EQ(n.gt.points, clean.gt.points);
    ASSERT_EQ(n.input.size(), clean.input.size());
    ASSERT_EQ(n.input.size(), 4096u);
    // The same subset and order: the noisy input is the clean one displaced.
    double sum = 0, sum2 = 0;
    const double m = 3.0 * double(n.input.size());
    for (size_t i = 0; i < n.input.size(); ++i)
        for (int d = 0; d < 3; ++d) {
            const double x = double(n.input.points[i][d]) - clean.input.points[i][d];
            sum += x, sum2 += x * x;
        }
    const double mean = sum / m, sd = std::sqrt((sum2 - m * mean * mean) / (m - 1));
    EXPECT_NEAR(sd, sigma, 0.03 * sigma);  // standard error of the std ~ 0.6%
    EXPECT_NEAR(mean, 0.0, 4 * sigma / std::sqrt(m));
}

TEST(UpsampleShapes, OutliersExactCountInTheEnlargedBox) {
    const json given = {{"shapes", "camel"},
                        {"gt_points", 2000},
                        {"ratio", 4},
                        {"normals", true},
                        {"outlier_fraction", 0.1}};
    const DatasetItem a = info().make(params(given), "camel", 5);
    ASSERT_EQ(a.input.size(), 500u + 50u);
    ASSERT_EQ(a.input.normals.size(), a.input.size());
    std::set<Key> gt;
    for (const auto& q : a.gt.points) gt.insert(key(q));
    Eigen::AlignedBox3d box;
    for (const auto& v : a.mesh->vertices) box.extend(v.cast<double>());
    const Vec3d lo = box.center() - 0.55 * box.sizes(), hi = box.center() + 0.55 * box.sizes();
    size_t outliers = 0, outside_shape_box = 0;
    std::vector<size_t> outlier_at;
    for (size_t i = 0; i < a.input.size(); ++i) {
        const Vec3f& q = a.input.points[i];
        if (gt.count(key(q))) continue;
        ++outliers;
        outlier_at.push_back(i);
        const Vec3d d = q.cast<double>();
        EXPECT_TRUE((d.array() >= lo.array()).all() && (d.array() <= hi.array()).all());
        if (!box.contains(d)) ++outside_shape_box;
        EXPECT_NEAR(a.input.normals[i].norm(), 1.0f, 1e-5f);
    }
    EXPECT_EQ(outliers, 50u);
    EXPECT_GT(outside_shape_box, 0u);  // the box is enlarged (P(none outside) ~ 0.75^50)
    // Shuffled in: not all at the end.
    EXPECT_LT(outlier_at.front(), 400u);
    // Rounding of the fraction.
    json r = given;
    r["outlier_fraction"] = 0.0031;  // 1.55 -> 2
    EXPECT_EQ(info().make(params(r), "camel", 5).input.size(), 502u);
}

TEST(UpsampleShapes, SeededAndDeterministic) {
    const Params p = params({{"shapes", "elephant"},
                             {"gt_points", 2048},
                             {"noise_sigma", 0.005},
                             {"outlier_fraction", 0.05}});
    const DatasetItem a = info().make(p, "elephant", 11), b = info().make(p, "elephant", 11),
                      c = info().make(p, "elephant", 12);
    EXPECT_EQ(a.input.points, b.input.points);
    EXPECT_EQ(a.gt.points, b.gt.points);
    EXPECT_EQ(a.gt.normals, b.gt.normals);
    EXPECT_NE(a.input.points, c.input.points);
    EXPECT_NE(a.gt.points, c.gt.points);
    EXPECT_EQ(a.mesh.get(), b.mesh.get());  // the normalised mesh is shared
}

TEST(UpsampleShapes, ParametersAreChecked) {
    EXPECT_THROW(info().items(params({{"shapes", "cow,no_such_shape"}})), ManifestError);
    EXPECT_THROW(info().items(params({{"shapes", "cow,cow"}})), ManifestError);
    EXPECT_THROW(info().items(params({{"shapes", "cow,,camel"}})), ManifestError);
    EXPECT_THROW(info().items(params({{"shapes", "cow"}, {"gt_points", 3}, {"ratio", 4}})),
                 ManifestError);
    EXPECT_THROW(params({{"outlier_fraction", 1.5}}), ManifestError);
    EXPECT_THROW(params({{"ratio", 0}}), ManifestError);
    EXPECT_THROW(info().make(params({{"shapes", "cow"}}), "camel", 1), Error);
}

}  // namespace
}  // namespace pcb
