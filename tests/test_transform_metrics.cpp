// Transform-error metrics (docs/metrics.md "Transform errors (registration)"): rms_deviation_m
// against a Monte Carlo estimate over the ball, rte/rre on known rotations, the Euler-sum
// convention, clamping, and the success thresholds.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "core/error.hpp"
#include "core/random.hpp"
#include "core/registry.hpp"

namespace pcb {
namespace {

constexpr double kRad = M_PI / 180.0;

std::map<std::string, double> eval(const std::string& metric, const MetricInput& in,
                                   const json& params = json::object()) {
    const MetricInfo* m = Registry::get().metric(metric);
    if (!m) throw Error("metric not registered: " + metric);
    return m->compute(in, resolve_params(m->params, params, "test"));
}

MetricInput poses(const Pose& T_est, const Pose& T_gt, const Cloud* source = nullptr) {
    MetricInput in;
    in.T_est = &T_est;
    in.T_gt = &T_gt;
    in.source = source;
    return in;
}

Vec3d random_unit(std::mt19937_64& rng) {
    for (;;) {
        const Vec3d v(2 * uniform01(rng) - 1, 2 * uniform01(rng) - 1, 2 * uniform01(rng) - 1);
        if (v.norm() > 0.1 && v.norm() <= 1) return v.normalized();
    }
}

Pose random_pose(std::mt19937_64& rng, double max_angle_rad, double max_shift) {
    Pose T = Pose::Identity();
    T.linear() = Eigen::AngleAxisd(max_angle_rad * uniform01(rng), random_unit(rng)).matrix();
    T.translation() =
        max_shift * Vec3d(2 * uniform01(rng) - 1, 2 * uniform01(rng) - 1, 2 * uniform01(rng) - 1);
    return T;
}

Cloud random_cloud(std::mt19937_64& rng, size_t n) {
    Cloud c;
    for (size_t i = 0; i < n; ++i)
        c.points.emplace_back(3 + 2 * uniform01(rng), -1 + 4 * uniform01(rng), uniform01(rng));
    return c;
}

Eigen::Matrix3d rot(int axis, double deg) {
    return Eigen::AngleAxisd(deg * kRad, Vec3d::Unit(axis)).matrix();
}

// RMS of ||T_est T_gt^-1 y - y|| for y uniform in the ball (c, R), by rejection sampling.
double monte_carlo_rms(const Pose& T_est, const Pose& T_gt, const Vec3d& c, double R,
                       std::mt19937_64& rng, int samples) {
    const Pose D = T_est * T_gt.inverse();
    double sum_sq = 0;
    for (int n = 0; n < samples;) {
        const Vec3d u(2 * uniform01(rng) - 1, 2 * uniform01(rng) - 1, 2 * uniform01(rng) - 1);
        if (u.squaredNorm() > 1) continue;
        const Vec3d y = c + R * u;
        sum_sq += (D * y - y).squaredNorm();
        ++n;
    }
    return std::sqrt(sum_sq / samples);
}

TEST(TransformMetrics, RmsDeviationMatchesMonteCarloOverTheBall) {
    std::mt19937_64 rng(20240611);
    const Cloud source = random_cloud(rng, 500);
    for (int trial = 0; trial < 5; ++trial) {
        SCOPED_TRACE(trial);
        const Pose T_gt = random_pose(rng, M_PI, 10.0);
        const Pose T_est = T_gt * random_pose(rng, 0.3, 0.5);  // an error of a few degrees / dm
        Vec3d c = Vec3d::Zero();
        for (const auto& p : source.points) c += T_gt * p.cast<double>();
        c /= static_cast<double>(source.size());
        double R = 0;
        for (const auto& p : source.points) R = std::max(R, (T_gt * p.cast<double>() - c).norm());
        const double got =
            eval("rms_deviation_m", poses(T_est, T_gt, &source)).at("rms_deviation_m");
        const double mc = monte_carlo_rms(T_est, T_gt, c, R, rng, 200000);
        EXPECT_NEAR(got, mc, 0.01 * mc);
        // A fixed radius replaces the bounding radius.
        const double got7 =
            eval("rms_deviation_m", poses(T_est, T_gt, &source), {{"radius_m", 7.0}})
                .at("rms_deviation_m");
        const double mc7 = monte_carlo_rms(T_est, T_gt, c, 7.0, rng, 200000);
        EXPECT_NEAR(got7, mc7, 0.01 * mc7);
    }
}

TEST(TransformMetrics, RmsDeviationIdentityAndPureTranslation) {
    std::mt19937_64 rng(3);
    const Cloud source = random_cloud(rng, 100);
    const Pose T_gt = random_pose(rng, M_PI, 5.0);
    EXPECT_NEAR(eval("rms_deviation_m", poses(T_gt, T_gt, &source)).at("rms_deviation_m"), 0.0,
                1e-12);
    const Vec3d t(0.3, -1.2, 0.4);
    const Pose T_est = Eigen::Translation3d(t) * T_gt;
    EXPECT_NEAR(eval("rms_deviation_m", poses(T_est, T_gt, &source)).at("rms_deviation_m"),
                t.norm(), 1e-12);
}

void expect_error_mentioning(const std::string& metric, const MetricInput& in,
                             const std::string& what) {
    try {
        eval(metric, in);
        ADD_FAILURE() << metric << " did not throw";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
}

TEST(TransformMetrics, MissingInputsAreErrorsSayingWhich) {
    const Pose I = Pose::Identity();
    Cloud source;
    source.points = {Vec3f(0, 0, 0), Vec3f(1, 0, 0)};
    for (const char* metric : {"rms_deviation_m", "transform_error"}) {
        MetricInput no_est = poses(I, I, &source), no_gt = poses(I, I, &source);
        no_est.T_est = nullptr, no_gt.T_gt = nullptr;
        expect_error_mentioning(metric, no_est, "T_est");
        expect_error_mentioning(metric, no_gt, "T_gt");
    }
    expect_error_mentioning("rms_deviation_m", poses(I, I), "source");
    const Cloud empty;
    expect_error_mentioning("rms_deviation_m", poses(I, I, &empty), "source");
    EXPECT_NO_THROW(eval("transform_error", poses(I, I)));  // needs no cloud
}

TEST(TransformMetrics, RreIsTheRotationAngle) {
    std::mt19937_64 rng(7);
    for (double theta : {0.0, 1.0, 45.0, 179.9}) {
        for (int trial = 0; trial < 4; ++trial) {
            SCOPED_TRACE(theta);
            const Pose T_gt = random_pose(rng, M_PI, 3.0);
            Pose T_est = T_gt;
            T_est.linear() = T_gt.linear() * Eigen::AngleAxisd(theta * kRad, random_unit(rng));
            const auto v = eval("transform_error", poses(T_est, T_gt));
            // arccos loses digits near 0: acos(1 - eps) ~ 1e-6 deg.
            EXPECT_NEAR(v.at("rre_deg"), theta, theta == 0 ? 1e-5 : 1e-9);
            EXPECT_NEAR(v.at("rte_m"), 0.0, 1e-12);
        }
    }
}

TEST(TransformMetrics, RteIsTheTranslationDistance) {
    Pose T_gt = Pose::Identity(), T_est = Pose::Identity();
    T_gt.translation() = Vec3d(1, 2, 3);
    T_est.translation() = Vec3d(4, 6, 3);
    T_est.linear() = rot(2, 30);
    EXPECT_DOUBLE_EQ(eval("transform_error", poses(T_est, T_gt)).at("rte_m"), 5.0);
}

TEST(TransformMetrics, EulerSumOfASingleAxisRotationIsItsAngle) {
    std::mt19937_64 rng(11);
    const Pose T_gt = random_pose(rng, M_PI, 1.0);
    for (int axis = 0; axis < 3; ++axis) {
        for (double theta : {10.0, -30.0, 80.0, -89.0, 120.0, 170.0}) {
            if (axis == 1 && std::fabs(theta) >= 90) continue;  // y is in [-90, 90] in ZYX
            SCOPED_TRACE(std::to_string(axis) + " " + std::to_string(theta));
            Pose T_est = T_gt;
            T_est.linear() = T_gt.linear() * rot(axis, theta);
            const auto v = eval("transform_error", poses(T_est, T_gt));
            EXPECT_NEAR(v.at("rre_euler_sum_deg"), std::fabs(theta), 1e-9);
            EXPECT_NEAR(v.at("rre_deg"), std::fabs(theta), 1e-9);
        }
    }
}

// R_gt^T R_est = Rz(a) Ry(b) Rx(c) with a, c in (-180, 180), b in (-90, 90): the ZYX angles are
// unique there, so the sum must be |a| + |b| + |c| (MATLAB rotm2eul 'ZYX').
TEST(TransformMetrics, EulerSumFollowsTheZyxConvention) {
    std::mt19937_64 rng(13);
    for (int trial = 0; trial < 50; ++trial) {
        const double a = 358 * uniform01(rng) - 179, b = 178 * uniform01(rng) - 89,
                     c = 358 * uniform01(rng) - 179;
        SCOPED_TRACE(std::to_string(a) + " " + std::to_string(b) + " " + std::to_string(c));
        const Pose T_gt = random_pose(rng, M_PI, 1.0);
        Pose T_est = T_gt;
        T_est.linear() = T_gt.linear() * rot(2, a) * rot(1, b) * rot(0, c);
        const auto v = eval("transform_error", poses(T_est, T_gt));
        EXPECT_NEAR(v.at("rre_euler_sum_deg"), std::fabs(a) + std::fabs(b) + std::fabs(c), 1e-7);
    }
    // Eigen's eulerAngles(2, 1, 0) agrees where its first angle, in [0, 180], is the ZYX one.
    const Eigen::Matrix3d R = rot(2, 30) * rot(1, -20) * rot(0, 50);
    const Vec3d e = R.eulerAngles(2, 1, 0) / kRad;
    EXPECT_NEAR(e.x(), 30, 1e-9);
    Pose T_est = Pose::Identity();
    T_est.linear() = R;
    EXPECT_NEAR(eval("transform_error", poses(T_est, Pose::Identity())).at("rre_euler_sum_deg"),
                e.cwiseAbs().sum(), 1e-9);
    // The order matters: R_gt^T R_est, not R_est^T R_gt (the sum differs for composite ones).
    const double swapped =
        eval("transform_error", poses(Pose::Identity(), T_est)).at("rre_euler_sum_deg");
    EXPECT_GT(std::fabs(swapped - 100.0), 1.0);
}

TEST(TransformMetrics, GimbalLockIsFinite) {
    Pose T_est = Pose::Identity();
    T_est.linear() = rot(1, 90) * rot(0, 25);
    const auto v = eval("transform_error", poses(T_est, Pose::Identity()));
    EXPECT_NEAR(v.at("rre_euler_sum_deg"), 115.0, 1e-6);
}

TEST(TransformMetrics, TraceAboveThreeFromRoundingClampsToZero) {
    Pose T_est = Pose::Identity();
    T_est.linear() = Eigen::Matrix3d::Identity() * (1 + 1e-12);  // trace 3 + 3e-12
    const auto v = eval("transform_error", poses(T_est, Pose::Identity()));
    EXPECT_EQ(v.at("rre_deg"), 0.0);
    EXPECT_EQ(v.at("success"), 1.0);
    for (const auto& [name, x] : v) EXPECT_TRUE(std::isfinite(x)) << name;
}

TEST(TransformMetrics, SuccessThresholdsAreStrict) {
    Pose T_est = Pose::Identity();
    T_est.translation() = Vec3d(2.0, 0, 0);  // rte exactly the default 2 m: a failure
    auto v = eval("transform_error", poses(T_est, Pose::Identity()));
    EXPECT_EQ(v.at("success"), 0.0);
    EXPECT_EQ(v.at("fail_pct"), 100.0);
    EXPECT_EQ(v.count("rte_m_ok"), 0u);
    EXPECT_EQ(v.count("rre_deg_ok"), 0u);
    EXPECT_EQ(v.count("rre_euler_sum_deg_ok"), 0u);

    T_est.translation() = Vec3d(1.999, 0, 0);
    v = eval("transform_error", poses(T_est, Pose::Identity()));
    EXPECT_EQ(v.at("success"), 1.0);
    EXPECT_EQ(v.at("fail_pct"), 0.0);
    EXPECT_EQ(v.at("rte_m_ok"), v.at("rte_m"));
    EXPECT_EQ(v.at("rre_deg_ok"), v.at("rre_deg"));

    T_est.translation() = Vec3d(0.5, 0, 0);
    EXPECT_EQ(eval("transform_error", poses(T_est, Pose::Identity()), {{"trans_threshold_m", 0.5}})
                  .at("success"),
              0.0);

    // Rotation: a threshold equal to the angle fails, the next double above succeeds.
    T_est = Pose::Identity();
    T_est.linear() = rot(0, 4.0);
    const double rre = eval("transform_error", poses(T_est, Pose::Identity())).at("rre_deg");
    EXPECT_EQ(eval("transform_error", poses(T_est, Pose::Identity()), {{"rot_threshold_deg", rre}})
                  .at("success"),
              0.0);
    v = eval("transform_error", poses(T_est, Pose::Identity()),
             {{"rot_threshold_deg", std::nextafter(rre, 10.0)}});
    EXPECT_EQ(v.at("success"), 1.0);
    T_est.linear() = rot(0, 5.5);  // over the default 5 deg
    v = eval("transform_error", poses(T_est, Pose::Identity()));
    EXPECT_EQ(v.at("success"), 0.0);
    EXPECT_EQ(v.count("rre_deg_ok"), 0u);
}

TEST(TransformMetrics, EulerSumConventionCountsAsTheUsipCode) {
    // rre_convention euler_sum: success = rte <= tau_t and Euler sum <= tau_r (both inclusive),
    // and an aligner that found no transform fails whatever its guess.
    const json euler = {{"rre_convention", "euler_sum"}};
    Pose T_est = Pose::Identity();
    T_est.translation() = Vec3d(2.0, 0, 0);  // exactly 2 m: a success here, a failure geodesic
    EXPECT_EQ(eval("transform_error", poses(T_est, Pose::Identity()), euler).at("success"), 1.0);
    EXPECT_EQ(eval("transform_error", poses(T_est, Pose::Identity())).at("success"), 0.0);
    T_est.translation() = Vec3d(std::nextafter(2.0, 3.0), 0, 0);
    EXPECT_EQ(eval("transform_error", poses(T_est, Pose::Identity()), euler).at("fail_pct"), 100.0);

    // Rotation about two axes: geodesic 4.2 deg passes 5 deg, the Euler sum (about 5.9) fails.
    T_est = Pose::Identity();
    T_est.linear() = rot(0, 3.0) * rot(1, 3.0);
    auto g = eval("transform_error", poses(T_est, Pose::Identity()));
    auto e = eval("transform_error", poses(T_est, Pose::Identity()), euler);
    ASSERT_LT(g.at("rre_deg"), 5.0);
    ASSERT_GT(g.at("rre_euler_sum_deg"), 5.0);
    EXPECT_EQ(g.at("success"), 1.0);
    EXPECT_EQ(e.at("success"), 0.0);
    EXPECT_EQ(e.count("rre_euler_sum_deg_ok"), 0u);
    EXPECT_EQ(e.at("rre_deg"), g.at("rre_deg"));  // the errors themselves do not change
    // The Euler sum exactly at the threshold succeeds (<=).
    e = eval("transform_error", poses(T_est, Pose::Identity()),
             {{"rre_convention", "euler_sum"}, {"rot_threshold_deg", g.at("rre_euler_sum_deg")}});
    EXPECT_EQ(e.at("success"), 1.0);
    EXPECT_EQ(e.at("rre_euler_sum_deg_ok"), e.at("rre_euler_sum_deg"));

    // No pose computed: a failure under euler_sum even when the guess is exact; geodesic keeps
    // judging the pose it is given.
    Alignment none;
    none.converged = false;
    const Pose exact = Pose::Identity();
    MetricInput in = poses(exact, exact);
    in.alignment = &none;
    EXPECT_EQ(eval("transform_error", in, euler).at("success"), 0.0);
    EXPECT_EQ(eval("transform_error", in).at("success"), 1.0);
    none.converged = true;
    EXPECT_EQ(eval("transform_error", in, euler).at("success"), 1.0);

    EXPECT_THROW(eval("transform_error", in, {{"rre_convention", "euler"}}), Error);
}

}  // namespace
}  // namespace pcb
