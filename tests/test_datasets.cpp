// Mesh catalogue (extraction from Debian's libcgal-demo archive) and the mesh_sample generator.
#include <gtest/gtest.h>
#include <stdlib.h>

#include <cmath>

#include "core/error.hpp"
#include "core/registry.hpp"
#include "datasets/catalogue.hpp"
#include "test_util.hpp"

namespace pcb {
namespace {

// Sets an environment variable for the scope of one test.
struct ScopedEnv {
    std::string name, old;
    bool had;
    ScopedEnv(const std::string& n, const std::string& value) : name(n) {
        const char* v = std::getenv(n.c_str());
        had = v != nullptr;
        if (had) old = v;
        setenv(n.c_str(), value.c_str(), 1);
    }
    ~ScopedEnv() { had ? setenv(name.c_str(), old.c_str(), 1) : unsetenv(name.c_str()); }
};

TEST(Datasets, CatalogueExtractsIntoAFreshCache) {
    test::TempDir cache;
    ScopedEnv env("PCB_CACHE_DIR", cache.path);
    const std::string path = catalogue_mesh_path("fandisk");
    EXPECT_EQ(path, cache.path + "/meshes/fandisk.off");
    const auto mesh = catalogue_mesh("bunny00");
    EXPECT_EQ(mesh->vertices.size(), 37706u);  // the counts in the OFF header of bunny00.off
    EXPECT_EQ(mesh->triangles.size(), 75408u);
    EXPECT_GT(mesh->area(), 0.0);
}

TEST(Datasets, MissingPackageIsNamed) {
    test::TempDir cache;
    ScopedEnv env("PCB_CACHE_DIR", cache.path);
    ScopedEnv data("PCB_CGAL_DATA", cache.path + "/absent.tar.gz");
    try {
        catalogue_mesh_path("cow");
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("libcgal-demo"), std::string::npos) << e.what();
    }
    EXPECT_THROW(catalogue_mesh_path("no_such_mesh"), Error);
}

TEST(Datasets, MeshSampleIsSeededNoisyAndNormalised) {
    const DatasetInfo* info = Registry::get().dataset("mesh_sample");
    ASSERT_NE(info, nullptr);
    const Params clean = resolve_params(
        info->params,
        json{{"mesh", "sphere"}, {"points", 5000}, {"gt_points", 3000}, {"normalize", true}}, "t");
    const Params noisy = resolve_params(
        info->params,
        json{{"mesh", "sphere"}, {"points", 5000}, {"noise_sigma", 0.01}, {"normalize", true}},
        "t");
    const DatasetItem a = info->make(clean, "sphere", 4);
    EXPECT_EQ(a.id, "sphere");
    ASSERT_EQ(a.input.size(), 5000u);
    ASSERT_EQ(a.gt.size(), 3000u);
    ASSERT_TRUE(a.mesh);
    // Normalised: every vertex within the unit sphere, at least one on it.
    double max_r = 0;
    for (const auto& v : a.mesh->vertices) max_r = std::max(max_r, v.cast<double>().norm());
    EXPECT_NEAR(max_r, 1.0, 0.05);
    // The same seed gives the same clean input; the noisy one departs by sigma per axis.
    const DatasetItem b = info->make(noisy, "sphere", 4);
    ASSERT_EQ(b.input.size(), a.input.size());
    double ss = 0;
    for (size_t i = 0; i < a.input.size(); ++i)
        ss += (b.input.points[i] - a.input.points[i]).cast<double>().squaredNorm();
    EXPECT_NEAR(std::sqrt(ss / (3.0 * a.input.size())), 0.01, 0.0005);
}

}  // namespace
}  // namespace pcb
