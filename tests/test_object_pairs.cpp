// object_pairs and the shared rotated-pair builder (datasets/rotated_pair.hpp): T_ab maps B onto
// the mesh in A's frame, the rotation angle stays within max_rotation_deg, seeding is exact.
#include <gtest/gtest.h>

#include <cmath>

#include "core/error.hpp"
#include "core/mesh_bvh.hpp"
#include "core/registry.hpp"
#include "datasets/catalogue.hpp"
#include "datasets/rotated_pair.hpp"
#include "io_test_util.hpp"

namespace pcb {
namespace {

constexpr double kPi = 3.141592653589793;

const DatasetInfo& info() {
    const DatasetInfo* d = Registry::get().dataset("object_pairs");
    EXPECT_NE(d, nullptr);
    return *d;
}

Params params(const json& given) { return resolve_params(info().params, given, "test"); }

bool same(const Cloud& a, const Cloud& b) {
    return a.points == b.points && a.normals == b.normals && a.colors == b.colors &&
           a.intensity == b.intensity;
}

double angle_deg(const Pose& t) { return Eigen::AngleAxisd(t.rotation()).angle() * 180.0 / kPi; }

// Largest distance of the points (mapped by T) from the mesh surface.
double max_surface_distance(const MeshBvh& bvh, const std::vector<Vec3f>& points, const Pose& T) {
    double worst = 0.0;
    for (const auto& p : points) worst = std::max(worst, bvh.closest(T * p.cast<double>()).dist);
    return worst;
}

TEST(ObjectPairs, ItemsAreMeshAndIndex) {
    const auto ids = info().items(params({{"meshes", "fandisk, cow"}, {"pairs_per_mesh", 2}}));
    EXPECT_EQ(ids, (std::vector<std::string>{"fandisk/0", "fandisk/1", "cow/0", "cow/1"}));
    EXPECT_GE(info().items(params(json::object())).size(), 8u);
    EXPECT_TRUE(iotest::throws_with(
        [] {
            info().items(params({{"meshes", "fandisk,nope"}}));
        },
        {"nope", "known"}));
    EXPECT_FALSE(info().is_loader());
}

TEST(ObjectPairs, ScannedViewsAreNoisyPartialAndRegistered) {
    const Params p = params({{"meshes", "fandisk"}, {"points", 4000}, {"mode", "scanned"}});
    const DatasetItem item = info().make(p, "fandisk/0", 3);
    ASSERT_TRUE(item.is_pair());
    const MeshBvh bvh(*item.mesh);  // normalised: bounding radius 1
    EXPECT_EQ(item.input.size(), 4000u);
    EXPECT_EQ(item.input_b->size(), 4000u);
    EXPECT_FALSE(item.input.has_normals());
    // The exact hits lie on the surface; the returns within the sensor noise of it, but for the
    // outliers (0.5%).
    EXPECT_LT(max_surface_distance(bvh, item.gt.points, Pose::Identity()), 1e-5);
    EXPECT_GT(item.gt.size(), 3900u);
    EXPECT_LT(item.gt.size(), 4000u);  // the outliers have no exact hit
    size_t near_b = 0;
    for (const auto& q : item.input_b->points)
        near_b += bvh.closest(*item.T_ab * q.cast<double>()).dist < 5 * 0.002;
    EXPECT_GT(near_b, 4000u * 98 / 100);
    // A scan sees one side: few points face away from the viewpoint's half of the sphere.
    Vec3d mean_a = Vec3d::Zero();
    for (const auto& q : item.gt.points) mean_a += q.cast<double>() / item.gt.size();
    EXPECT_GT(mean_a.norm(), 0.05);
}

TEST(ObjectPairs, TabMapsBOntoTheMeshInAsFrame) {
    for (const char* mesh : {"fandisk", "bunny00"}) {
        SCOPED_TRACE(mesh);
        const Params p = params({{"meshes", mesh}, {"points", 3000}});
        const DatasetItem item = info().make(p, std::string(mesh) + "/0", 7);
        ASSERT_TRUE(item.is_pair());
        ASSERT_TRUE(item.T_ab.has_value());
        ASSERT_TRUE(item.mesh);
        EXPECT_EQ(item.input.size(), 3000u);
        EXPECT_EQ(item.input_b->size(), 3000u);
        EXPECT_TRUE(item.input_b->has_normals());
        // The mesh is the catalogue mesh scaled into the unit sphere (A's frame).
        double radius = 0.0;
        Vec3d centre = Vec3d::Zero();
        for (const auto& v : item.mesh->vertices) centre += v.cast<double>();
        centre /= static_cast<double>(item.mesh->vertices.size());
        for (const auto& v : item.mesh->vertices)
            radius = std::max(radius, (v.cast<double>() - centre).norm());
        EXPECT_NEAR(radius, 1.0, 1e-5);
        EXPECT_NEAR(centre.norm(), 0.0, 1e-5);
        EXPECT_EQ(item.mesh->triangles.size(), catalogue_mesh(mesh)->triangles.size());

        const MeshBvh bvh(*item.mesh);
        const double scale = 1.0;  // unit sphere
        EXPECT_LT(max_surface_distance(bvh, item.input.points, Pose::Identity()), 1e-5 * scale);
        EXPECT_LT(max_surface_distance(bvh, item.input_b->points, *item.T_ab), 1e-5 * scale);
        // B itself is rotated away from the surface (the rotation is not the identity).
        EXPECT_GT(max_surface_distance(bvh, item.input_b->points, Pose::Identity()), 1e-2);
        // Rotated normals: T_ab's rotation brings B's normals back to the triangles' normals.
        size_t agree = 0;
        for (size_t i = 0; i < item.input_b->size(); ++i) {
            const Vec3d q = *item.T_ab * item.input_b->points[i].cast<double>();
            const Vec3d n = item.T_ab->rotation() * item.input_b->normals[i].cast<double>();
            const Vec3d tn = bvh.triangle_normal(bvh.closest(q).triangle);
            if (std::abs(n.dot(tn)) > 0.999) ++agree;  // edges may pick a neighbouring face
        }
        EXPECT_GT(agree, item.input_b->size() * 9 / 10);
        // gt = A's clean sample; T_ab is a pure rotation about the origin.
        EXPECT_TRUE(same(item.gt, item.input));
        EXPECT_LT(item.T_ab->translation().norm(), 1e-12);
        // B is an independent sample, not A rotated.
        const Pose t_ab = *item.T_ab;
        double nearest_pair = 1e9;
        for (size_t i = 0; i < 50; ++i)
            nearest_pair = std::min(nearest_pair, (t_ab * item.input_b->points[i].cast<double>() -
                                                   item.input.points[i].cast<double>())
                                                      .norm());
        EXPECT_GT(nearest_pair, 1e-4);
    }
}

TEST(ObjectPairs, RotationAngleStaysWithinTheLimit) {
    for (double max_deg : {0.0, 15.0, 45.0, 180.0}) {
        SCOPED_TRACE(max_deg);
        const Params p = params({{"meshes", "fandisk"},
                                 {"points", 50},
                                 {"pairs_per_mesh", 30},
                                 {"max_rotation_deg", max_deg}});
        double largest = 0.0;
        for (const auto& id : info().items(p)) {
            const auto item = info().make(p, id, 3);
            const double a = angle_deg(*item.T_ab);
            EXPECT_LE(a, max_deg + 1e-9) << id;
            largest = std::max(largest, a);
        }
        // 30 angles uniform in [0, max]: the largest is above max/2 unless max is 0.
        if (max_deg > 0)
            EXPECT_GT(largest, 0.5 * max_deg);
        else
            EXPECT_EQ(largest, 0.0);
    }
}

TEST(ObjectPairs, RandomRotationAxisAndAngleAreUniform) {
    std::mt19937_64 rng(5);
    const int n = 4000;
    double mean_angle = 0.0;
    Vec3d mean_axis = Vec3d::Zero();
    double mean_z2 = 0.0;
    for (int i = 0; i < n; ++i) {
        const Eigen::AngleAxisd aa(random_rotation(rng, 120.0));
        mean_angle += aa.angle() * 180.0 / kPi / n;
        mean_axis += aa.axis() / n;
        mean_z2 += aa.axis().z() * aa.axis().z() / n;
        EXPECT_LE(aa.angle() * 180.0 / kPi, 120.0 + 1e-9);
    }
    EXPECT_NEAR(mean_angle, 60.0, 2.0);  // uniform on [0, 120]: mean 60, std of mean ~0.55
    EXPECT_LT(mean_axis.norm(), 0.06);   // uniform on the sphere: mean 0, std ~0.009 per axis
    EXPECT_NEAR(mean_z2, 1.0 / 3.0, 0.03);
}

TEST(ObjectPairs, SameSeedSameBitsOtherSeedDiffers) {
    const Params p = params({{"meshes", "cow"}, {"points", 500}, {"noise_sigma", 0.01}});
    const auto a = info().make(p, "cow/0", 11), b = info().make(p, "cow/0", 11),
               c = info().make(p, "cow/0", 12);
    EXPECT_TRUE(same(a.input, b.input));
    EXPECT_TRUE(same(*a.input_b, *b.input_b));
    EXPECT_TRUE(same(a.gt, b.gt));
    EXPECT_EQ(a.T_ab->matrix(), b.T_ab->matrix());
    EXPECT_FALSE(same(a.input, c.input));
    EXPECT_FALSE(same(*a.input_b, *c.input_b));
    EXPECT_NE(a.T_ab->matrix(), c.T_ab->matrix());
    // Two items of one configuration differ too (the item id enters the seed).
    const Params two = params({{"meshes", "cow"}, {"points", 500}, {"pairs_per_mesh", 2}});
    EXPECT_FALSE(same(info().make(two, "cow/0", 11).input, info().make(two, "cow/1", 11).input));
}

TEST(ObjectPairs, NoiseMovesTheInputsOffTheSurfaceButNotTheGroundTruth) {
    const Params p = params({{"meshes", "fandisk"}, {"points", 2000}, {"noise_sigma", 0.01}});
    const auto item = info().make(p, "fandisk/0", 2);
    const MeshBvh bvh(*item.mesh);
    EXPECT_LT(max_surface_distance(bvh, item.gt.points, Pose::Identity()), 1e-5);
    double sum_a = 0.0, sum_b = 0.0;
    for (const auto& q : item.input.points) sum_a += bvh.closest(q.cast<double>()).dist;
    for (const auto& q : item.input_b->points)
        sum_b += bvh.closest(*item.T_ab * q.cast<double>()).dist;
    // Mean distance of an isotropic 3D Gaussian offset to a plane: sigma * sqrt(2 / pi) ~ 0.008.
    EXPECT_NEAR(sum_a / 2000, 0.01 * std::sqrt(2.0 / kPi), 0.002);
    EXPECT_NEAR(sum_b / 2000, 0.01 * std::sqrt(2.0 / kPi), 0.002);
}

TEST(ObjectPairs, ZeroRotationGivesIdentity) {
    const Params p = params({{"meshes", "fandisk"}, {"points", 100}, {"max_rotation_deg", 0.0}});
    const auto item = info().make(p, "fandisk/0", 1);
    EXPECT_TRUE(item.T_ab->matrix().isApprox(Eigen::Matrix4d::Identity(), 0.0));
}

}  // namespace
}  // namespace pcb
