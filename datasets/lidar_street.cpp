// lidar_street generator (docs/protocols.md C, KITTI-like; Oxford-like with random_yaw): an
// HDL-64E-like LiDAR (datasets/lidar.hpp) on a vehicle driving along the street of
// datasets/street_scene.hpp. Scan i is taken at x = i·spacing_m in the right-hand lane
// (y = −1.5 m) at sensor_height_m, with a lateral offset uniform in ±lateral_jitter_m and a
// heading uniform in ±yaw_jitter_deg about +x, both drawn from layout_seed and i; random_yaw
// adds a heading uniform in [0°, 360°) from its own stream, so the positions stay the same. The
// position is rounded to the nearest float so the ray origin is exactly the pose. Poses, like
// the street, depend only on the params; the range noise only on the item's seed.
#include <cmath>
#include <cstdio>

#include "core/error.hpp"
#include "core/hash.hpp"
#include "core/random.hpp"
#include "core/registry.hpp"
#include "datasets/lidar.hpp"
#include "datasets/street_scene.hpp"

namespace pcb {

namespace {

constexpr double kDeg = M_PI / 180.0;

int scan_index(const Params& p, const std::string& item) {
    if (item.rfind("scan_", 0) != 0 || item.size() < 6 ||
        item.find_first_not_of("0123456789", 5) != std::string::npos)
        throw Error("lidar_street: unknown item '" + item + "' (expected scan_NNN)");
    const long i = std::stol(item.substr(5));
    if (i < 0 || i >= p.integer("scans"))
        throw Error("lidar_street: no scan " + item +
                    " (scans = " + std::to_string(p.integer("scans")) + ")");
    return static_cast<int>(i);
}

std::string scan_id(int i) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "scan_%03d", i);
    return buf;
}

double to_float_grid(double v) { return static_cast<double>(static_cast<float>(v)); }

DatasetItem make_scan(const Params& p, const std::string& item, uint64_t seed) {
    const int i = scan_index(p, item);
    const auto world = street_world(p);
    const Pose T = street_scan_pose(p, i);
    return scan_item(
        "lidar_street", item,
        scan_lidar(world->scene, *world->caster, street_lidar(p), T, seed, sensor_threads()), T,
        world->scene.mesh, p);
}

}  // namespace

StreetLayout street_layout(const Params& p) {
    StreetLayout l;
    l.seed = static_cast<uint64_t>(p.integer("layout_seed"));
    const double range = p.real("max_range_m");
    l.x_begin_m = -range;
    l.x_end_m = static_cast<double>(p.integer("scans") - 1) * p.real("spacing_m") + range;
    return l;
}

std::shared_ptr<const StreetWorld> street_world(const Params& p) {
    const StreetLayout layout = street_layout(p);
    // The key: the seed and the blocks the extent covers (what build_street_scene builds).
    const json key = {layout.seed, std::floor(layout.x_begin_m / kStreetBlockM),
                      std::floor(layout.x_end_m / kStreetBlockM)};
    return cached_world<StreetWorld>(key.dump(), [&] {
        auto world = std::make_shared<StreetWorld>();
        world->scene = build_street_scene(layout, &world->stats);
        world->caster = std::make_unique<RayCaster>(world->scene.mesh);
        return world;
    });
}

Pose street_scan_pose(const Params& p, int scan) {
    const auto layout_seed = static_cast<uint64_t>(p.integer("layout_seed"));
    std::mt19937_64 rng(derive_seed(layout_seed, "pose/" + std::to_string(scan)));
    const double lateral = (2 * uniform01(rng) - 1) * p.real("lateral_jitter_m");
    double yaw_deg = (2 * uniform01(rng) - 1) * p.real("yaw_jitter_deg");
    if (p.boolean("random_yaw")) {
        std::mt19937_64 yaw_rng(derive_seed(layout_seed, "random_yaw/" + std::to_string(scan)));
        yaw_deg += 360.0 * uniform01(yaw_rng);
    }
    Pose T = Pose::Identity();
    T.linear() = Eigen::AngleAxisd(yaw_deg * kDeg, Vec3d::UnitZ()).toRotationMatrix();
    T.translation() =
        Vec3d(to_float_grid(scan * p.real("spacing_m")), to_float_grid(kStreetLaneY + lateral),
              to_float_grid(p.real("sensor_height_m")));
    return T;
}

LidarModel street_lidar(const Params& p) {
    LidarModel m;
    m.beams = static_cast<int>(p.integer("beams"));
    m.azimuth_step_deg = p.real("azimuth_step_deg");
    m.max_range_m = p.real("max_range_m");
    m.range_noise_m = p.real("range_noise_m");
    m.noise = p.boolean("noise");
    return m;
}

namespace {

// The sensor's and the layout's defaults are the structs' (datasets/lidar.hpp,
// datasets/street_scene.hpp), written once there.
const LidarModel kLidar;
const StreetLayout kLayout;

PCB_REGISTER_GENERATOR(
    "lidar_street",
    sequence_source(
        [](const Params& p) {
            std::vector<std::string> ids;
            for (int i = 0; i < p.integer("scans"); ++i) ids.push_back(scan_id(i));
            return ids;
        },
        make_scan,
        [](const Params& p) {
            std::vector<Pose> poses;
            for (int i = 0; i < p.integer("scans"); ++i) poses.push_back(street_scan_pose(p, i));
            return poses;
        }),
    1,
    "KITTI-like LiDAR scans along a street (ground, road with kerbs and sidewalks, buildings, "
    "parked cars, street lights, signs, trees; 40 m blocks laid out by layout_seed): an "
    "HDL-64E-like scanner (64 beams evenly from -24.9 to +2 deg, 0.17 deg azimuth step = 2118 "
    "columns, 0.9-120 m, Gaussian range noise sigma = 2 cm along the beam) every spacing_m along "
    "the road; items scan_000.. in the sensor frame (x forward, y left, z up) with intensity = "
    "reflectance x |cos incidence|; gt = the exact hit of every return with its normal; pose = "
    "T_world_sensor. random_yaw = Oxford-like (a uniform random heading per scan). Pair scans in "
    "the manifest: \"pairs\": {\"max_distance_m\": 10}",
    param("scans", 100, at_least(1), "number of scans", "scans"),
    param("spacing_m", 2.0, positive(), "distance between consecutive scans along the road", "m"),
    param("lateral_jitter_m", 0.25, in_range(0.0, 1.0),
          "sideways offset of each scan from the lane centre, uniform in +-this", "m"),
    param("yaw_jitter_deg", 2.0, in_range(0.0, 180.0),
          "heading of each scan about the road direction, uniform in +-this", "deg"),
    param("random_yaw", false,
          "Oxford-like: each scan also turns by a uniform random angle about the up axis (the "
          "positions stay the same)"),
    param("sensor_height_m", 1.73, in_range(0.5, 4.0), "LiDAR height above the road", "m"),
    param("layout_seed", static_cast<int>(kLayout.seed), at_least(0),
          "seed of the street layout and of the scan poses (not of the noise)"),
    param("noise", kLidar.noise, "Gaussian range noise (false: exact ranges)"),
    param("range_noise_m", kLidar.range_noise_m, at_least(0.0),
          "sigma of the range noise along the beam", "m"),
    param("max_range_m", kLidar.max_range_m, in_range(1.0, 1000.0),
          "farthest return; the street reaches this far beyond the first and last scan", "m"),
    param("azimuth_step_deg", kLidar.azimuth_step_deg, in_range(0.01, 90.0),
          "horizontal step, rounded so that round(360/step) columns close the turn", "deg"),
    param("beams", kLidar.beams, in_range(1, 512), "laser channels, evenly from -24.9 to +2 deg"),
    param("input_normals", false, "give the input cloud the ground-truth normals"),
    param("with_mesh", false, "keep the street mesh (in the scan's frame) as the item's mesh"));

}  // namespace
}  // namespace pcb
