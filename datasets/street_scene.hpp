// The street of `lidar_street` (docs/protocols.md C; papers/002, KITTI-like): a straight road
// along the world x axis with kerbs and sidewalks, buildings on both sides, parked cars, poles
// with street lights and signs, and trees, laid out by a seed. The world frame: x along the
// road, y to the left of a vehicle driving towards +x, z up, the road surface at z = 0.
//
// Cross-section (|y|, metres): 0–3 driving lanes (a dashed centre line at y = 0, solid lines at
// |y| = 3), 3–5 parking lanes, kerb (0.15 m high) at 5, sidewalk 5–8, then the buildings, set
// back 0.5–4 m from the sidewalk, on ground that reaches |y| = 60. The street is made of 40 m
// blocks: block k covers x in [40k, 40k + 40) and its content is drawn from its own seed,
// derive_seed(layout_seed, "block/k"), so a longer street adds blocks without moving anything
// in the blocks it already had.
#pragma once

#include <cstdint>
#include <memory>

#include "core/params.hpp"
#include "datasets/lidar.hpp"
#include "datasets/raycast.hpp"
#include "datasets/scene.hpp"

namespace pcb {

struct StreetLayout {
    uint64_t seed = 1;     // layout seed (objects, sizes, colours)
    double x_begin_m = 0;  // the street covers at least [x_begin_m, x_end_m]: every 40 m block
    double x_end_m = 200;  // that meets this interval
};

/// Size and make-up of a built street (for the report and the tests).
struct StreetStats {
    int blocks = 0, buildings = 0, cars = 0, poles = 0, signs = 0, trees = 0;
    double x_begin_m = 0, x_end_m = 0;  // the blocks' extent
};

/// Builds the street scene (deterministic in the layout).
Scene build_street_scene(const StreetLayout& layout, StreetStats* stats = nullptr);

constexpr double kStreetBlockM = 40.0;       // block length along x
constexpr double kStreetLaneY = -1.5;        // the vehicle drives in the right-hand lane
constexpr double kStreetRoadHalfM = 5.0;     // kerb line
constexpr double kStreetKerbM = 0.15;        // kerb / sidewalk height
constexpr double kStreetSidewalkM = 3.0;     // sidewalk width
constexpr double kStreetGroundHalfM = 60.0;  // ground reaches |y| = 60

// ---- lidar_street (the generator's params; defined in lidar_street.cpp) ----

struct StreetWorld {
    Scene scene;
    StreetStats stats;
    std::unique_ptr<RayCaster> caster;
};

/// The street of these generator params: the layout seed, and an extent covering every scan
/// position plus max_range_m on both ends. Built once per process and layout, in a small cache
/// that may drop old worlds: keep the returned pointer (not a reference into it) while in use.
std::shared_ptr<const StreetWorld> street_world(const Params& p);
/// The layout of these generator params (what street_world builds).
StreetLayout street_layout(const Params& p);
/// T_world_sensor of scan i: a pure function of the params (layout_seed, not the data seed).
Pose street_scan_pose(const Params& p, int scan);
/// The LiDAR of these params (HDL-64E-like defaults, the params' overrides).
LidarModel street_lidar(const Params& p);

}  // namespace pcb
