// torchscript_upsampler (methods/learned/torchscript_upsampler.cpp, docs/learned.md
// "Upsamplers") on tiny models of tests/learned/make_tiny_models.py whose outputs are known
// functions of the patch: the patches are the nearest points of the seeds, normalised and mapped
// back; the merge gives exactly round(ratio N) points for any ratio (several passes above the
// model's r) and for an input smaller than one patch; the same seed gives the same points at 1
// and 2 threads; contract violations are errors naming the file and the field or output.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "core/error.hpp"
#include "core/random.hpp"
#include "core/registry.hpp"
#include "learned_models.hpp"
#include "test_util.hpp"

namespace pcb {
namespace {

using test::tiny_model;

Cloud apply(const std::string& model, const json& extra, const Cloud& in, Context& ctx) {
    json given = {{"model", model}};
    for (const auto& [k, v] : extra.items()) given[k] = v;
    const MethodInfo* info = Registry::get().method("torchscript_upsampler");
    return info->make_cloud_stage(resolve_params(info->params, given, "torchscript_upsampler"))
        ->apply(in, ctx);
}

// n points uniformly in the ball of radius r about c.
std::vector<Vec3f> ball(size_t n, const Vec3d& c, double r, std::mt19937_64& rng) {
    std::vector<Vec3f> p;
    while (p.size() < n) {
        const Vec3d d(2 * uniform01(rng) - 1, 2 * uniform01(rng) - 1, 2 * uniform01(rng) - 1);
        if (d.norm() <= 1.0) p.push_back((c + r * d).cast<float>());
    }
    return p;
}

bool contains(const std::vector<Vec3f>& set, const Vec3f& q, double tol) {
    return std::any_of(set.begin(), set.end(),
                       [&](const Vec3f& p) { return (p - q).cast<double>().norm() <= tol; });
}

// Two clusters of exactly P = 32 points (the tiny model's patch), 100 m apart: every patch is a
// whole cluster, so up_half (row c P + n = (1 - c/2) patch[n] in the normalised frame) makes each
// input point and the point halfway to its cluster's centroid. Ratio 2 keeps exactly those 128
// distinct positions (FPS takes distinct positions before duplicates).
TEST(LearnedUpsampler, PatchesAreNearestPointsMappedBackToTheirFrame) {
    std::mt19937_64 rng(7);
    Cloud in;
    std::vector<Vec3f> expected;
    for (const Vec3d& c : {Vec3d(0, 0, 0), Vec3d(100, 20, -5)}) {
        const std::vector<Vec3f> cl = ball(32, c, 2.0, rng);
        Vec3d centre = Vec3d::Zero();
        for (const Vec3f& p : cl) centre += p.cast<double>() / 32.0;
        for (const Vec3f& p : cl) {
            in.points.push_back(p);
            expected.push_back(p);
            expected.push_back(((p.cast<double>() + centre) / 2.0).cast<float>());
        }
    }
    Context ctx{3, 1};
    const Cloud out = apply(tiny_model("up_half"), {{"ratio", 2}}, in, ctx);
    ASSERT_EQ(out.size(), 128u);
    EXPECT_EQ(ctx.counts.at("patches"), 6.0);  // floor(64 / 32 * 3)
    EXPECT_EQ(ctx.counts.at("passes"), 1.0);
    EXPECT_EQ(ctx.counts.at("points_made"), 6.0 * 64);
    for (const Vec3f& q : out.points) EXPECT_TRUE(contains(expected, q, 1e-4)) << q.transpose();
    for (const Vec3f& e : expected) EXPECT_TRUE(contains(out.points, e, 1e-4)) << e.transpose();
    EXPECT_FALSE(out.has_normals());
}

TEST(LearnedUpsampler, ExactCountForAnyRatioAndInputsSmallerThanAPatch) {
    std::mt19937_64 rng(9);
    Cloud in;
    in.points = ball(500, Vec3d(1, 2, 3), 0.5, rng);
    struct Case {
        size_t n;
        double ratio;
        int passes;
    };
    for (const Case& c : {Case{500, 2.0, 1}, Case{500, 1.5, 1}, Case{500, 3.0, 2},
                          Case{500, 5.0, 3}, Case{10, 2.0, 1}, Case{10, 4.0, 2}, Case{1, 3.0, 2}}) {
        SCOPED_TRACE(std::to_string(c.n) + " x " + std::to_string(c.ratio));
        Cloud part;
        part.points.assign(in.points.begin(), in.points.begin() + long(c.n));
        Context ctx{5, 2};
        const Cloud out = apply(tiny_model("up_half"), {{"ratio", c.ratio}}, part, ctx);
        EXPECT_EQ(out.size(), size_t(std::lround(c.ratio * double(c.n))));
        EXPECT_EQ(ctx.counts.at("passes"), c.passes);
        EXPECT_EQ(ctx.counts.at("points_short"), 0.0);
        for (const Vec3f& q : out.points) EXPECT_TRUE(q.allFinite());
    }
    // Non-finite input points are left out; an input without finite points is an error.
    Cloud with_nan = in;
    with_nan.points[3] = Vec3f(NAN, 0, 0);
    Context ctx{5, 1};
    EXPECT_EQ(apply(tiny_model("up_half"), {{"ratio", 2}}, with_nan, ctx).size(), 998u);
    EXPECT_EQ(ctx.counts.at("points_nonfinite"), 1.0);
    Cloud only_nan;
    only_nan.points = {Vec3f(NAN, 0, 0)};
    EXPECT_THROW(apply(tiny_model("up_half"), {}, only_nan, ctx), Error);
}

TEST(LearnedUpsampler, SameSeedSamePointsAtOneAndTwoThreads) {
    std::mt19937_64 rng(11);
    Cloud in;
    in.points = ball(700, Vec3d(0, 0, 0), 1.0, rng);
    Context a{21, 1}, b{21, 2}, other{22, 2};
    const Cloud x = apply(tiny_model("up_half"), {{"ratio", 3}}, in, a);
    const Cloud y = apply(tiny_model("up_half"), {{"ratio", 3}}, in, b);
    const Cloud z = apply(tiny_model("up_half"), {{"ratio", 3}}, in, other);
    ASSERT_EQ(x.size(), 2100u);
    EXPECT_EQ(x.points, y.points);
    EXPECT_NE(x.points, z.points);  // another seed, other FPS starts, other patches
}

// Two passes (r = 2, ratio 3): between them the output is cut to r times the first pass's
// input, so the second pass starts from 1000 points, not the ~2900 the overlapping patches make
// (without the cut it made 17664 points; with it at most seeds_ratio x r x 1000 = 6000).
TEST(LearnedUpsampler, PassesAreThinnedInBetween) {
    std::mt19937_64 rng(17);
    Cloud in;
    in.points = ball(500, Vec3d(0, 0, 0), 1.0, rng);
    Context ctx{3, 1};
    const Cloud out = apply(tiny_model("up_half"), {{"ratio", 3}}, in, ctx);
    EXPECT_EQ(out.size(), 1500u);
    EXPECT_EQ(ctx.counts.at("passes"), 2.0);
    EXPECT_LE(ctx.counts.at("points_made"), 6000.0);
    EXPECT_GE(ctx.counts.at("points_made"), 1500.0);
}

TEST(LearnedUpsampler, ContractViolationsAreErrorsNamingTheFile) {
    std::mt19937_64 rng(13);
    Cloud in;
    in.points = ball(100, Vec3d(0, 0, 0), 1.0, rng);
    const auto message = [&](const std::string& model) -> std::string {
        try {
            Context ctx{1, 1};
            apply(tiny_model(model), {}, in, ctx);
        } catch (const Error& e) {
            return e.what();
        }
        return "no error";
    };
    // floor(100 / 32 * 3) = 9 patches in one call
    EXPECT_NE(message("up_bad_shape").find("output 'points' has shape [9,32,3], expected [9,64,3]"),
              std::string::npos)
        << message("up_bad_shape");
    EXPECT_NE(message("up_nan").find("non-finite"), std::string::npos) << message("up_nan");
    EXPECT_NE(message("up_bad_features").find("pcbench.json/features"), std::string::npos)
        << message("up_bad_features");
    EXPECT_NE(message("up_bad_frame")
                  .find("pcbench.json/frame is \"sensor\", expected "
                        "\"unit_sphere_patch\""),
              std::string::npos)
        << message("up_bad_frame");
    EXPECT_NE(message("up_no_ratio").find("pcbench.json/up_ratio is missing"), std::string::npos)
        << message("up_no_ratio");
    // up_ratio 1 would never reach a ratio above 1 (the passes multiply by it): refused at load.
    EXPECT_NE(message("up_ratio_one").find("pcbench.json/up_ratio is 1, expected an integer"),
              std::string::npos)
        << message("up_ratio_one");
    EXPECT_NE(message("det_shift")
                  .find("pcbench.json/kind is \"detector\", expected "
                        "\"upsampler\""),
              std::string::npos)
        << message("det_shift");
    for (const std::string m : {"up_bad_shape", "up_nan", "det_shift"})
        EXPECT_NE(message(m).find(tiny_model(m)), std::string::npos) << "names the file";
}

}  // namespace
}  // namespace pcb
