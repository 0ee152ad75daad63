// Core pieces: parameter schema, seeds, portable random draws, cloud/mesh checks, sampling.
#include <gtest/gtest.h>

#include <cmath>

#include "core/error.hpp"
#include "core/hash.hpp"
#include "core/params.hpp"
#include "core/random.hpp"
#include "core/types.hpp"
#include "datasets/sampling.hpp"

namespace pcb {
namespace {

TEST(Params, ResolveFillsDefaultsAndNormalisesNumbers) {
    const std::vector<ParamSpec> specs = {
        param("leaf_m", 0.01, positive(), "edge", "m"), param("k", 10, at_least(1), "neighbours"),
        param("mode", "a", one_of({"a", "b"}), "mode"), param("flag", false, "a flag")};
    const Params p = resolve_params(specs, json{{"leaf_m", 1}, {"k", 4.0}}, "/x");
    EXPECT_TRUE(p.values()["leaf_m"].is_number_float());
    EXPECT_EQ(p.real("leaf_m"), 1.0);
    EXPECT_TRUE(p.values()["k"].is_number_integer());
    EXPECT_EQ(p.integer("k"), 4);
    EXPECT_EQ(p.str("mode"), "a");
    EXPECT_FALSE(p.boolean("flag"));
}

TEST(Params, RejectsWrongTypesRangesAndNames) {
    const std::vector<ParamSpec> specs = {param("leaf_m", 0.01, positive(), "edge", "m"),
                                          param("k", 10, in_range(1, 20), "neighbours"),
                                          param("mode", "a", one_of({"a", "b"}), "mode")};
    auto message = [&](const json& given) {
        try {
            resolve_params(specs, given, "/p");
        } catch (const ManifestError& e) {
            return std::string(e.what());
        }
        return std::string("no error");
    };
    EXPECT_NE(message({{"leaf_m", 0.0}}).find("/p/leaf_m: expected real > 0"), std::string::npos);
    EXPECT_NE(message({{"leaf_m", "x"}}).find("expected real"), std::string::npos);
    EXPECT_NE(message({{"k", 2.5}}).find("/p/k: expected int in [1, 20]"), std::string::npos);
    EXPECT_NE(message({{"k", 21}}).find("got 21"), std::string::npos);
    EXPECT_NE(message({{"mode", "c"}}).find("one of a|b"), std::string::npos);
    EXPECT_NE(message({{"leaf", 1}}).find("unknown parameter; known: leaf_m, k, mode"),
              std::string::npos);
}

TEST(Params, ParseAssignmentsTypesValues) {
    const json j = parse_assignments({"a=1", "b=0.5", "c=true", "d=hello", "e=1e-3"});
    EXPECT_TRUE(j["a"].is_number_integer());
    EXPECT_DOUBLE_EQ(j["b"].get<double>(), 0.5);
    EXPECT_TRUE(j["c"].get<bool>());
    EXPECT_EQ(j["d"], "hello");
    EXPECT_DOUBLE_EQ(j["e"].get<double>(), 1e-3);
    EXPECT_THROW(parse_assignments({"novalue"}), ManifestError);
}

TEST(Hash, Sha256MatchesFipsVectors) {
    EXPECT_EQ(sha256_hex("abc"),
              "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
    EXPECT_EQ(sha256_hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
    EXPECT_EQ(sha256_hex(std::string(1000000, 'a')),
              "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
    EXPECT_EQ(hash64("abc"), 0xba7816bf8f01cfeaULL);
}

TEST(Hash, DerivedSeedsDifferPerTagAndAreStable) {
    // Golden: splitmix64(7 ^ first 64 bits of sha256("abc")), computed with Python's hashlib.
    EXPECT_EQ(derive_seed(7, "abc"), 905568999254573964ULL);
    EXPECT_NE(derive_seed(7, "run"), derive_seed(8, "run"));
    EXPECT_NE(derive_seed(7, "run"), derive_seed(7, "run2"));
    // SplitMix64 reference value (Vigna's splitmix64.c with state 0: first output).
    EXPECT_EQ(splitmix64(0), 0xe220a8397b1dcdafULL);
}

TEST(Random, StreamsArePortableAndWellDistributed) {
    std::mt19937_64 a(42), b(42);
    double sum = 0, sum_sq = 0;
    const int n = 200000;
    for (int i = 0; i < n; ++i) {
        const double u = uniform01(a);
        ASSERT_EQ(u, uniform01(b));
        ASSERT_GE(u, 0.0);
        ASSERT_LT(u, 1.0);
    }
    for (int i = 0; i < n; ++i) {
        const double z = normal01(a);
        sum += z, sum_sq += z * z;
    }
    EXPECT_NEAR(sum / n, 0.0, 0.01);      // 4.5 sigma of the mean
    EXPECT_NEAR(sum_sq / n, 1.0, 0.015);  // ~4.7 sigma of the variance
    std::mt19937_64 c;  // [rand.predef]: the 10000th output of a default-constructed engine
    c.discard(9999);
    EXPECT_EQ(c(), 9981545732273789042ULL);
}

TEST(Types, CloudCheckRejectsPartlyFilledFields) {
    Cloud c;
    c.points = {Vec3f(0, 0, 0), Vec3f(1, 0, 0)};
    EXPECT_NO_THROW(c.check());
    c.normals = {Vec3f(0, 0, 1)};
    EXPECT_THROW(c.check(), Error);
    c.normals.push_back(Vec3f(0, 0, 1));
    EXPECT_NO_THROW(c.check());
    Cloud d = c.empty_like();
    d.push_from(c, 1);
    EXPECT_EQ(d.size(), 1u);
    EXPECT_EQ(d.normals.size(), 1u);
    EXPECT_TRUE(d.colors.empty());
}

Mesh unit_square() {  // two triangles covering [0,1]^2 at z = 0
    Mesh m;
    m.vertices = {Vec3f(0, 0, 0), Vec3f(1, 0, 0), Vec3f(1, 1, 0), Vec3f(0, 1, 0)};
    m.triangles = {{0, 1, 2}, {0, 2, 3}};
    return m;
}

TEST(Types, MeshAreaAndIndexCheck) {
    Mesh m = unit_square();
    EXPECT_DOUBLE_EQ(m.area(), 1.0);
    m.triangles.push_back({0, 1, 7});
    EXPECT_THROW(m.check("sq.off"), Error);
}

TEST(Sampling, UniformOnSurfaceAndAreaWeighted) {
    // A 1x1 square (area 1) and a 3x1 rectangle (area 3) far apart: 1/4 of the samples on the
    // square; within each, the mean is the centre and the x variance is width^2 / 12.
    Mesh m = unit_square();
    const int base = 4;
    for (const Vec3f& v : {Vec3f(10, 0, 0), Vec3f(13, 0, 0), Vec3f(13, 1, 0), Vec3f(10, 1, 0)})
        m.vertices.push_back(v);
    m.triangles.push_back({base, base + 1, base + 2});
    m.triangles.push_back({base, base + 2, base + 3});
    std::mt19937_64 rng(3);
    const size_t n = 200000;
    const Cloud c = sample_surface_uniform(m, n, rng, true);
    ASSERT_EQ(c.size(), n);
    size_t on_square = 0;
    double mean_x = 0, mean_y = 0, var_y = 0;
    for (size_t i = 0; i < n; ++i) {
        EXPECT_EQ(c.points[i].z(), 0.0f);
        EXPECT_NEAR(std::fabs(c.normals[i].z()), 1.0f, 1e-6f);
        if (c.points[i].x() < 5) {
            ++on_square;
            mean_x += c.points[i].x(), mean_y += c.points[i].y();
            var_y += (c.points[i].y() - 0.5) * (c.points[i].y() - 0.5);
        }
    }
    const double share = static_cast<double>(on_square) / n;
    EXPECT_NEAR(share, 0.25, 0.005);  // binomial sigma ~ 0.001
    EXPECT_NEAR(mean_x / on_square, 0.5, 0.005);
    EXPECT_NEAR(mean_y / on_square, 0.5, 0.005);
    EXPECT_NEAR(var_y / on_square, 1.0 / 12.0, 0.002);
}

TEST(Sampling, SameSeedSameCloudBitwise) {
    const Mesh m = unit_square();
    std::mt19937_64 a(9), b(9);
    const Cloud ca = sample_surface_uniform(m, 1000, a, false);
    const Cloud cb = sample_surface_uniform(m, 1000, b, false);
    ASSERT_EQ(ca.points.size(), cb.points.size());
    for (size_t i = 0; i < ca.size(); ++i) ASSERT_TRUE(ca.points[i] == cb.points[i]);
}

TEST(Sampling, GaussianNoiseHasTheRequestedSigma) {
    Cloud c;
    c.points.assign(100000, Vec3f(1, 2, 3));
    std::mt19937_64 rng(5);
    add_gaussian_noise(c, 0.01, rng);
    double ss = 0;
    for (const auto& p : c.points) ss += (p - Vec3f(1, 2, 3)).cast<double>().squaredNorm();
    EXPECT_NEAR(std::sqrt(ss / (3.0 * c.size())), 0.01, 0.0002);
}

}  // namespace
}  // namespace pcb
