// Transform errors of a registration (docs/metrics.md "Transform errors (registration)"):
// rms_deviation_m (Jenkinson, FSL) and transform_error (rte_m, rre_deg, rre_euler_sum_deg,
// success / fail_pct at the KITTI/Oxford thresholds, and the errors of successful pairs only).
// inlier_ratio and ransac_iterations are reported by the aligner, not here.
#include <algorithm>
#include <cmath>
#include <limits>

#include "core/error.hpp"
#include "core/registry.hpp"

namespace pcb {
namespace {

constexpr double kDegPerRad = 180.0 / M_PI;

void require_poses(const MetricInput& in, const std::string& metric) {
    if (!in.T_est)
        throw Error(metric + ": no estimated pose T_est (the run has no aligner output)");
    if (!in.T_gt) throw Error(metric + ": no ground-truth pose T_gt (the dataset item has none)");
}

// E^2 = (R^2/5) trace(A^T A) + ||t + A c||^2 with M = T_est T_gt^-1 - I (docs/metrics.md; Jenkinson
// 1999, FSL rmsdiff): the RMS over x uniform in the ball of radius R around c of
// ||(T_est T_gt^-1 - I) x||, i.e. of ||T_est s - T_gt s|| for s = T_gt^-1 x in source frame.
std::map<std::string, double> rms_deviation(const MetricInput& in, const Params& params) {
    require_poses(in, "rms_deviation_m");
    if (!in.source || in.source->empty())
        throw Error("rms_deviation_m: no source cloud (needed for the centroid c)");
    const Pose& T_gt = *in.T_gt;
    Vec3d c = Vec3d::Zero();
    for (const auto& p : in.source->points) c += T_gt * p.cast<double>();
    c /= static_cast<double>(in.source->size());
    double radius = params.real("radius_m");
    if (radius <= 0) {
        radius = 0;
        for (const auto& p : in.source->points)
            radius = std::max(radius, (T_gt * p.cast<double>() - c).norm());
    }
    const Eigen::Matrix4d M = (*in.T_est * T_gt.inverse()).matrix() - Eigen::Matrix4d::Identity();
    const Eigen::Matrix3d A = M.topLeftCorner<3, 3>();
    const Vec3d t = M.topRightCorner<3, 1>();
    const double e2 =
        radius * radius / 5.0 * (A.transpose() * A).trace() + (t + A * c).squaredNorm();
    return {{"rms_deviation_m", std::sqrt(std::max(0.0, e2))}};
}

// Euler angles (z, y, x) with R = Rz(z) Ry(y) Rx(x): MATLAB rotm2eul's default 'ZYX' sequence,
// which 3DFeat-Net and USIP call in Utils.compareTransform (scripts/Utils.m); the same angles as
// transforms3d mat2euler(R, 'sxyz'). Ranges z, x in (-pi, pi], y in [-pi/2, pi/2]; at gimbal
// lock (cos y < 10 eps, MATLAB's test) z = 0 and x takes the whole rotation about the axis.
Vec3d euler_zyx(const Eigen::Matrix3d& R) {
    const double cy = std::hypot(R(0, 0), R(1, 0));
    const double y = std::atan2(-R(2, 0), cy);
    if (cy < 10 * std::numeric_limits<double>::epsilon())
        return {0.0, y, std::atan2(-R(1, 2), R(1, 1))};
    return {std::atan2(R(1, 0), R(0, 0)), y, std::atan2(R(2, 1), R(2, 2))};
}

std::map<std::string, double> transform_error(const MetricInput& in, const Params& params) {
    require_poses(in, "transform_error");
    const Pose &T_est = *in.T_est, &T_gt = *in.T_gt;
    const double rte = (T_est.translation() - T_gt.translation()).norm();
    const Eigen::Matrix3d dR = T_gt.linear().transpose() * T_est.linear();
    // Clamped: rounding can push the trace of a near-identity product just above 3.
    const double cos_angle = std::clamp((dR.trace() - 1.0) / 2.0, -1.0, 1.0);
    const double rre = std::acos(cos_angle) * kDegPerRad;
    const double euler_sum = euler_zyx(dR).cwiseAbs().sum() * kDegPerRad;
    const double tau_t = params.real("trans_threshold_m"), tau_r = params.real("rot_threshold_deg");
    // geodesic: ours (strict); euler_sum: what 3DFeat-Net's/USIP's evaluation code counts (<=,
    // on the Euler-angle sum, and an aligner that computed no pose is a failure).
    const bool euler = params.str("rre_convention") == "euler_sum";
    const bool computed = !in.alignment || in.alignment->converged;
    const bool ok =
        euler ? computed && rte <= tau_t && euler_sum <= tau_r : rte < tau_t && rre < tau_r;
    std::map<std::string, double> out = {{"rte_m", rte},
                                         {"rre_deg", rre},
                                         {"rre_euler_sum_deg", euler_sum},
                                         {"success", ok ? 1.0 : 0.0},
                                         {"fail_pct", ok ? 0.0 : 100.0}};
    if (ok) {  // absent for failed pairs, so a table's mean/std runs over successful pairs only
        out["rte_m_ok"] = rte;
        out["rre_deg_ok"] = rre;
        out["rre_euler_sum_deg_ok"] = euler_sum;
    }
    return out;
}

PCB_REGISTER_METRIC(
    "rms_deviation_m", rms_deviation, 1,
    "Jenkinson's RMS deviation (FSL rmsdiff): M = T_est T_gt^-1 - I, A = M[0:3,0:3], "
    "t = M[0:3,3], E^2 = (R^2/5) trace(A^T A) + ||t + A c||^2, c = centroid of the source "
    "cloud mapped by T_gt, R = radius of the sphere around c bounding it (or radius_m). The "
    "RMS of ||T_est x - T_gt x|| over a ball of radius R. Needs T_est, T_gt, source cloud",
    params(param("radius_m", 0.0, at_least(0.0),
                 "radius R of the ball; 0 = the bounding radius of the mapped source cloud", "m")),
    output("rms_deviation_m", Direction::lower, "m", "RMS displacement over the ball"));
PCB_REGISTER_METRIC(
    "transform_error", transform_error, 2,
    "registration errors of T_est against T_gt (T_target_source): rte_m = ||t_est - t_gt||; "
    "rre_deg = arccos(clamp((trace(R_gt^T R_est) - 1)/2, -1, 1)) (geodesic); "
    "rre_euler_sum_deg = sum |Euler angles of R_gt^T R_est|, ZYX sequence (R = Rz Ry Rx, "
    "MATLAB rotm2eul default, as 3DFeat-Net/USIP compareTransform; = transforms3d 'sxyz'); "
    "success (rre_convention geodesic) = rte_m < trans_threshold_m and rre_deg < "
    "rot_threshold_deg (strict; KITTI/Oxford 2 m, 5 deg); (euler_sum, as 3DFeat-Net's/USIP's "
    "evaluation code) = the aligner computed a pose (converged) and rte_m <= trans_threshold_m "
    "and rre_euler_sum_deg <= rot_threshold_deg; fail_pct = 100 (1 - success), whose mean over "
    "pairs is Fail %. "
    "The *_ok values are reported for successful pairs only: their mean/std over pairs are "
    "the mean/std over successful pairs",
    params(param("trans_threshold_m", 2.0, positive(),
                 "success needs rte_m below this (at most this for euler_sum)", "m"),
           param("rot_threshold_deg", 5.0, positive(),
                 "success needs the RRE of rre_convention below this (at most this for "
                 "euler_sum)",
                 "deg"),
           param("rre_convention", "geodesic", one_of({"geodesic", "euler_sum"}),
                 "which RRE decides success: geodesic (rre_deg, strict <, the default) or "
                 "euler_sum (rre_euler_sum_deg, <= on both errors, a pose the aligner could not "
                 "compute a failure: 3DFeat-Net's/USIP's counting, for papers/002's Fail %)")),
    output("rte_m", Direction::lower, "m", "relative translation error"),
    output("rre_deg", Direction::lower, "deg", "geodesic relative rotation error"),
    output("rre_euler_sum_deg", Direction::lower, "deg",
           "sum of |ZYX Euler angles| of R_gt^T R_est (3DFeat-Net/USIP RRE)"),
    output("success", Direction::higher, "",
           "1 if rte_m and the rre_convention's RRE are within the thresholds"),
    output("fail_pct", Direction::lower, "%", "100 (1 - success); mean over pairs = Fail %"),
    output("rte_m_ok", Direction::lower, "m", "rte_m of a successful pair (absent otherwise)"),
    output("rre_deg_ok", Direction::lower, "deg",
           "rre_deg of a successful pair (absent otherwise)"),
    output("rre_euler_sum_deg_ok", Direction::lower, "deg",
           "rre_euler_sum_deg of a successful pair (absent otherwise)"));

}  // namespace
}  // namespace pcb
