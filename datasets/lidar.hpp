// A spinning multi-beam LiDAR over a Scene (Velodyne HDL-64E-like), docs/protocols.md C.
//
// Sensor frame: x forward, y left, z up (KITTI's velodyne frame). Beam b (0 = lowest) points at
// elevation θ_b = min_elevation_deg + b·(max − min)/(beams − 1) above the x-y plane; column c
// at azimuth φ_c = c·360°/columns, counter-clockwise from +x (towards +y) seen from above, where
// columns = round(360 / azimuth_step_deg): the requested step is rounded so that the columns
// close the full turn evenly (0.17° → 2118 columns, an actual step of 0.169972°; 64 × 2118 =
// 135,552 rays a scan). The ray of (b, c) has the unit direction
// (cos θ_b cos φ_c, cos θ_b sin φ_c, sin θ_b) and starts at the sensor origin: every laser sits
// at the origin (no per-laser offsets) and the whole turn is taken at one pose (no motion
// during the sweep, as in de-skewed scans).
//
// A ray returns when its first hit lies in [min_range_m, max_range_m] (the true range decides;
// a hit nearer than min_range_m blocks the beam and gives no return). The returned range is the
// true range plus Gaussian noise of σ = range_noise_m along the beam. Intensity = reflectance of
// the hit material × |cos| of the incidence angle (the angle between the beam and the surface
// normal), in [0, 1]; it is not noisy.
#pragma once

#include <cstdint>

#include "core/types.hpp"
#include "datasets/depth_camera.hpp"  // Scan
#include "datasets/raycast.hpp"
#include "datasets/scene.hpp"

namespace pcb {

struct LidarModel {
    int beams = 64;                    // laser channels (rings), evenly spaced in elevation
    double min_elevation_deg = -24.9;  // elevation of beam 0 (the lowest), above the x-y plane
    double max_elevation_deg = 2.0;    // elevation of beam beams−1 (the highest)
    double azimuth_step_deg = 0.17;    // requested horizontal step; see columns()
    double min_range_m = 0.9;          // nearer hits block the beam and return nothing
    double max_range_m = 120.0;        // farther hits return nothing
    double range_noise_m = 0.02;       // σ of the Gaussian range noise along the beam
    bool noise = true;                 // false: exact ranges (no draws at all)

    /// round(360 / azimuth_step_deg), at least 1.
    int columns() const;
    /// Elevation of beam b in degrees (beams == 1: min_elevation_deg).
    double elevation_deg(int beam) const;
    /// Azimuth of column c in degrees: c · 360 / columns().
    double azimuth_deg(int column) const;
    /// Unit sensor-frame direction of the ray of (beam, column).
    Vec3d direction(int beam, int column) const;
    /// Rays of one turn: beams · columns().
    size_t rays() const;
    /// Throws pcb::Error on an invalid model (no beams, a step outside (0, 360], ranges out of
    /// order, a negative σ).
    void check() const;
};

/// One turn of the LiDAR at T_world_sensor. Rays are cast in column-major order (column 0 first,
/// within a column beam 0 first) and the returns keep that order. `cloud`: sensor-frame points
/// with intensity; `truth`: for every returned point, in the same order, the exact hit (sensor
/// frame) with the unit surface normal turned towards the sensor. With noise on, one standard
/// normal is drawn per ray (returned or not) in ray order from `seed`, so the result does not
/// depend on `threads` and a ray's noise does not depend on which other rays return. A noisy
/// range ≤ 0 (a draw below −min_range/σ) drops the point.
Scan scan_lidar(const Scene& scene, const RayCaster& caster, const LidarModel& model,
                const Pose& T_world_sensor, uint64_t seed, int threads);

}  // namespace pcb
