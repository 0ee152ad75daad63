// Pinhole sensors over a Scene: a Kinect-like depth camera and a structured-light scanner.
// Points come out in the camera frame (x right, y down, z forward, OpenCV convention).
#pragma once

#include <cstdint>

#include "core/params.hpp"
#include "core/registry.hpp"
#include "core/types.hpp"
#include "datasets/raycast.hpp"
#include "datasets/scene.hpp"

namespace pcb {

struct PinholeCamera {
    int width = 640, height = 480;
    double fx = 580, fy = 580;
    double cx = 319.5, cy = 239.5;
    /// Scaled image (0.5 → 320×240 with half the focal length), same field of view.
    PinholeCamera scaled(double s) const;
};

/// One hit per pixel, row-major, and the camera-frame direction of each pixel's ray
/// (z component 1, so t is the depth along the optical axis).
std::vector<Hit> cast_pinhole(const RayCaster& caster, const PinholeCamera& cam,
                              const Pose& T_world_cam, int threads,
                              std::vector<Vec3f>* dirs_cam = nullptr);

/// Kinect-like depth camera (Khoshelham & Elberink 2012 noise, disparity quantisation).
struct DepthCameraModel {
    PinholeCamera camera;      // 640×480, f = 580 px
    double min_range_m = 0.5;  // depth (z) limits of a return
    double max_range_m = 5.0;
    double sigma_z_coeff = 1.425e-3;  // σ_z = coeff · z² (m)
    double baseline_m = 0.075;        // disparity d = f·b/z, quantised to disparity_step_px
    double disparity_step_px = 0.125;
    double max_incidence_deg = 80.0;  // no return when the ray meets the surface flatter
    double flying_edge_m = 0.1;       // a depth jump to a 4-neighbour larger than this is an edge
    double flying_prob = 0.5;         // chance that an edge pixel is a flying pixel
    bool noise = true;                // false: exact depths, no quantisation, no flying pixels
    // Effects of a real Kinect that are off by default (the defaults give the scans of before
    // they existed, bit for bit); docs/datasets.md has the set calibrated on real frames.
    /// IR projector offset along the camera's x axis (m); 0 = none. A pixel returns only where its
    /// surface point is seen from the projector too (a second ray cast, from the projector to the
    /// point) and faces it: the shadow band behind a depth edge, f·b·(1/z_near − 1/z_far) wide.
    double projector_baseline_m = 0.0;
    /// Chance that a black surface returns nothing, falling linearly to 0 at brightness
    /// dark_threshold ((r + g + b) / 3 of the scene colour, over 255); 0 = none.
    double dark_dropout = 0.0;
    double dark_threshold = 0.25;
    /// Chance of no return rising linearly from 0 at this incidence to 1 at max_incidence_deg;
    /// at or above max_incidence_deg = none.
    double grazing_dropout_deg = 90.0;
    /// Returned depths rounded to this step (OpenNI: whole millimetres); 0 = none.
    double depth_resolution_m = 0.0;
    /// Columns at the image's left / right edge that never return (the correlation window of
    /// the disparity search does not fit there).
    int invalid_left_px = 0;
    int invalid_right_px = 0;
};

/// A scan: `cloud` = what the sensor returns (positions, scene colours); `truth` = for every
/// returned point but the outliers, in the same order, the exact surface point its ray hit, with
/// the unit surface normal facing the camera and the colour. Flying pixels keep their true hit in
/// `truth`; outliers (structured light) come last in `cloud` and have no truth.
struct Scan {
    Cloud cloud;
    Cloud truth;
    size_t flying = 0;    // returned points that are flying pixels
    size_t outliers = 0;  // the last `outliers` points of cloud
};

/// Scans `scene` from pose T_world_cam. Noise is drawn in pixel order from `seed`: the result
/// does not depend on `threads`.
Scan scan_depth_camera(const Scene& scene, const RayCaster& caster, const DepthCameraModel& m,
                       const Pose& T_world_cam, uint64_t seed, int threads);

/// Structured-light scanner: dense, small Gaussian noise along the ray, scattered outliers,
/// holes (discs of the image without returns).
struct StructuredLightModel {
    PinholeCamera camera{1280, 1024, 1400, 1400, 639.5, 511.5};
    double sigma_m = 0.0005;          // Gaussian noise along the ray
    double outlier_fraction = 0.005;  // extra points, uniform in the returns' bounding box
    int holes = 6;                    // discs of the image with no return
    double hole_radius_px = 25;
    double max_incidence_deg = 75.0;
};

Scan scan_structured_light(const Scene& scene, const RayCaster& caster,
                           const StructuredLightModel& m, const Pose& T_world_cam, uint64_t seed,
                           int threads);

/// The dataset item of a sensor-generator view (room_scan, lidar_street): input = the scan's
/// cloud (+ the true normals when `input_normals` is set in p), gt = the exact hits, pose =
/// T_world_sensor, mesh = the scene mesh in the sensor frame when `with_mesh` is set in p.
/// Throws naming `who` when the scan returned no points.
DatasetItem scan_item(const std::string& who, const std::string& id, Scan scan,
                      const Pose& T_world_sensor, const Mesh& scene_mesh, const Params& p);

/// Threads a sensor generator casts with (DatasetInfo::make has no thread argument; the result
/// does not depend on it): every hardware thread.
int sensor_threads();

/// Camera pose at `eye` looking at `target` with world +z up (camera y points down).
Pose look_at(const Vec3d& eye, const Vec3d& target);

}  // namespace pcb
