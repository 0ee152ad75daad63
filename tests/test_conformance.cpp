// Conformance over the registry: every method, metric and dataset generator registered runs on a
// tiny input with its default parameters, returns a well-formed result, and gives the same result
// twice for the same seed.
#include <gtest/gtest.h>

#include <cmath>

#include "core/random.hpp"
#include "core/registry.hpp"

namespace pcb {
namespace {

// 400 points on two planes with normals, colours and intensity, so every optional field is
// exercised (scale ~ 0.2 m, so default leaf and radius parameters see several points).
Cloud tiny_cloud(bool all_fields) {
    std::mt19937_64 rng(11);
    Cloud c;
    for (int i = 0; i < 400; ++i) {
        const bool wall = i % 2;
        const float a = static_cast<float>(uniform01(rng) * 0.2),
                    b = static_cast<float>(uniform01(rng) * 0.2);
        c.points.push_back(wall ? Vec3f(a, 0.f, b) : Vec3f(a, b, 0.f));
        if (!all_fields) continue;
        c.normals.push_back(wall ? Vec3f(0, 1, 0) : Vec3f(0, 0, 1));
        c.colors.push_back(
            Rgb8{static_cast<uint8_t>(i % 256), static_cast<uint8_t>(wall ? 200 : 20), 7});
        c.intensity.push_back(static_cast<float>(i) / 400.f);
    }
    return c;
}

bool same(const Cloud& a, const Cloud& b) {
    return a.points == b.points && a.normals == b.normals && a.colors == b.colors &&
           a.intensity == b.intensity;
}

Params defaults(const std::vector<ParamSpec>& specs) {
    return resolve_params(specs, json::object(), "defaults");
}

TEST(Conformance, EveryMethodRunsAndIsDeterministic) {
    ASSERT_FALSE(Registry::get().methods().empty());
    for (const auto& [name, info] : Registry::get().methods()) {
        SCOPED_TRACE(name);
        ASSERT_TRUE(info.make_cloud_stage) << name << " has no factory";
        EXPECT_FALSE(info.doc.empty());
        for (const auto& p : info.params) {
            EXPECT_FALSE(p.doc.empty()) << p.name;
            json v = p.default_value;
            EXPECT_EQ(p.check(v), "") << "default of " << p.name << " violates its own constraint";
        }
        for (bool fields : {false, true}) {
            const Cloud in = tiny_cloud(fields);
            auto stage = info.make_cloud_stage(defaults(info.params));
            Context c1{123, 1}, c2{123, 2};
            const Cloud a = stage->apply(in, c1);
            const Cloud b = info.make_cloud_stage(defaults(info.params))->apply(in, c2);
            EXPECT_NO_THROW(a.check(name));
            EXPECT_TRUE(same(a, b)) << "two runs with the same seed differ";
            for (const auto& p : a.points) ASSERT_TRUE(p.allFinite());
            if (info.kind == StageKind::filter && !a.empty()) {  // filters keep the fields
                EXPECT_EQ(a.has_normals(), in.has_normals());
                EXPECT_EQ(a.has_colors(), in.has_colors());
                EXPECT_EQ(a.has_intensity(), in.has_intensity());
            }
        }
    }
}

TEST(Conformance, EveryMetricReportsItsRegisteredOutputs) {
    const Cloud pred = tiny_cloud(true), gt = tiny_cloud(false);
    Mesh mesh;
    mesh.vertices = {Vec3f(0, 0, 0), Vec3f(0.2f, 0, 0), Vec3f(0.2f, 0.2f, 0), Vec3f(0, 0.2f, 0)};
    mesh.triangles = {{0, 1, 2}, {0, 2, 3}};
    // Every input a metric may need: poses, keypoints of two views, view B's cloud.
    Pose t_gt = Pose::Identity(), t_est = Pose::Identity();
    t_gt.translate(Vec3d(0.01, 0, 0));
    t_est.rotate(Eigen::AngleAxisd(0.02, Vec3d::UnitZ()));
    Keypoints kp_a, kp_b;
    for (size_t i = 0; i < 20; ++i) {
        kp_a.points.push_back(pred.points[i * 3]);
        kp_b.points.push_back(gt.points[i * 5]);
        kp_a.source_index.push_back(static_cast<int64_t>(i * 3));
        kp_b.source_index.push_back(static_cast<int64_t>(i * 5));
        kp_a.response.push_back(1.f), kp_b.response.push_back(1.f);
    }
    for (const auto& [name, info] : Registry::get().metrics()) {
        SCOPED_TRACE(name);
        ASSERT_FALSE(info.outputs.empty());
        MetricInput in;
        in.pred = &pred, in.input = &pred, in.gt = &gt, in.mesh = &mesh;
        in.T_est = &t_est, in.T_gt = &t_gt, in.source = &gt;
        in.kp_a = &kp_a, in.kp_b = &kp_b, in.T_ab = &t_gt, in.cloud_b = &gt;
        in.stage_time_s = {{"filter", 0.5}};
        in.seed = 5;
        const auto a = info.compute(in, defaults(info.params));
        const auto b = info.compute(in, defaults(info.params));
        ASSERT_FALSE(a.empty());
        for (const auto& [value, number] : a) {
            const MetricOutput* out = Registry::get().output_for(value);
            ASSERT_NE(out, nullptr) << value << " is not a registered output";
            EXPECT_TRUE(std::isfinite(number)) << value;
            if (!out->timing) {
                EXPECT_EQ(number, b.at(value)) << value;
            }
        }
    }
}

TEST(Conformance, EveryDatasetGeneratorIsSeeded) {
    for (const auto& [name, info] : Registry::get().datasets()) {
        SCOPED_TRACE(name);
        const Params p = defaults(info.params);
        const auto items = info.items(p);
        ASSERT_FALSE(items.empty());
        const DatasetItem a = info.make(p, items[0], 1), b = info.make(p, items[0], 1),
                          c = info.make(p, items[0], 2);
        EXPECT_FALSE(a.input.empty());
        EXPECT_NO_THROW(a.input.check(name));
        EXPECT_TRUE(same(a.input, b.input)) << "same seed, different clouds";
        EXPECT_TRUE(same(a.gt, b.gt));
        EXPECT_FALSE(same(a.input, c.input)) << "the seed is not used";
    }
}

}  // namespace
}  // namespace pcb
