// room_scan generator. The room: floor (checker), four walls (tiled colours) with posters,
// ceiling, `boxes` boxes and `cylinders` cylinders on the floor, catalogue meshes standing on the
// boxes; laid out by `layout_seed` so every view sees the same room. The camera sits on an arm of
// `arm_radius_m` about a vertical axis through the pivot, looks outwards, pitched by `pitch_deg`,
// and turns by `step_deg` between views. Each view: the depth camera's cloud (camera frame,
// colours), gt = the exact surface points of the same returns with normals, pose = T_world_cam.
#include "datasets/room_scan.hpp"

#include <cmath>

#include "core/error.hpp"
#include "core/hash.hpp"
#include "core/random.hpp"
#include "core/registry.hpp"
#include "datasets/catalogue.hpp"
#include "datasets/sampling.hpp"

namespace pcb {

namespace {

constexpr double kDeg = M_PI / 180.0;

Rgb8 random_colour(std::mt19937_64& rng, int lo = 40, int hi = 230) {
    auto c = [&] { return static_cast<uint8_t>(lo + uniform_index(rng, hi - lo + 1)); };
    const uint8_t r = c(), g = c(), b = c();
    return {r, g, b};
}

Rgb8 darker(const Rgb8& c, double f) {
    return {static_cast<uint8_t>(c.r * f), static_cast<uint8_t>(c.g * f),
            static_cast<uint8_t>(c.b * f)};
}

Pose at(double x, double y, double z, double yaw_deg = 0.0) {
    Pose T = Pose::Identity();
    T.translation() = Vec3d(x, y, z);
    T.linear() = Eigen::AngleAxisd(yaw_deg * kDeg, Vec3d::UnitZ()).toRotationMatrix();
    return T;
}

struct Footprint {
    double x, y, r;
};

std::unique_ptr<RoomWorld> build_room(const Params& p) {
    auto world = std::make_unique<RoomWorld>();
    Scene& s = world->scene;
    std::mt19937_64 rng(derive_seed(static_cast<uint64_t>(p.integer("layout_seed")), "room"));
    const double W = p.real("room_width_m"), D = p.real("room_depth_m"),
                 H = p.real("room_height_m");
    const double wall = 0.1;

    Material floor;
    floor.pattern = Material::Pattern::checker;
    floor.colour = {176, 136, 96};
    floor.colour2 = {120, 84, 56};
    floor.cell_m = 0.5f;
    s.add_box(at(0, 0, -wall / 2), Vec3f(W + 2 * wall, D + 2 * wall, wall), s.add_material(floor));
    Material ceiling;
    ceiling.colour = {235, 235, 228};
    s.add_box(at(0, 0, H + wall / 2), Vec3f(W + 2 * wall, D + 2 * wall, wall),
              s.add_material(ceiling));
    for (int k = 0; k < 4; ++k) {
        Material m;
        m.pattern = Material::Pattern::tiles;
        m.colour = random_colour(rng, 120, 240);
        m.colour2 = darker(m.colour, 0.75);
        m.cell_m = 0.3f;
        const uint16_t id = s.add_material(m);
        if (k < 2)
            s.add_box(at(0, (k ? 1 : -1) * (D + wall) / 2, H / 2), Vec3f(W + 2 * wall, wall, H),
                      id);
        else
            s.add_box(at((k == 3 ? 1 : -1) * (W + wall) / 2, 0, H / 2), Vec3f(wall, D, H), id);
    }
    // Posters: thin coloured panels on the walls.
    for (int k = 0; k < 8; ++k) {
        Material m;
        m.pattern = k % 2 ? Material::Pattern::checker : Material::Pattern::tiles;
        m.colour = random_colour(rng);
        m.colour2 = random_colour(rng);
        m.cell_m = 0.08f + 0.08f * static_cast<float>(uniform01(rng));
        const uint16_t id = s.add_material(m);
        const double w = 0.5 + 0.7 * uniform01(rng), h = 0.4 + 0.5 * uniform01(rng);
        const double z = 1.0 + (H - 1.6) * uniform01(rng);
        const int side = k % 4;
        const double inset = 0.01 + 0.003 * k;  // overlapping posters never share a plane
        if (side < 2) {
            const double x = (uniform01(rng) - 0.5) * (W - w - 0.4);
            s.add_box(at(x, (side ? 1 : -1) * (D / 2 - inset), z), Vec3f(w, 0.02f, h), id);
        } else {
            const double y = (uniform01(rng) - 0.5) * (D - w - 0.4);
            s.add_box(at((side == 3 ? 1 : -1) * (W / 2 - inset), y, z), Vec3f(0.02f, w, h), id);
        }
    }

    // Furniture on the floor, away from the arm and from each other.
    const double keep_out = p.real("arm_radius_m") + 0.8;
    const double px = p.real("pivot_x_m"), py = p.real("pivot_y_m");
    std::vector<Footprint> placed;
    auto place = [&](double r, double& x, double& y) {
        for (int tries = 0; tries < 500; ++tries) {
            x = (uniform01(rng) - 0.5) * (W - 2 * r - 0.1);
            y = (uniform01(rng) - 0.5) * (D - 2 * r - 0.1);
            bool ok = std::hypot(x - px, y - py) > keep_out + r;
            for (const auto& f : placed) ok = ok && std::hypot(x - f.x, y - f.y) > f.r + r + 0.05;
            if (ok) {
                placed.push_back({x, y, r});
                return true;
            }
        }
        return false;
    };
    struct Top {
        double x, y, z, r;
    };
    std::vector<Top> tops;
    for (int k = 0; k < p.integer("boxes"); ++k) {
        const double sx = 0.4 + 0.8 * uniform01(rng), sy = 0.4 + 0.5 * uniform01(rng);
        const double sz = 0.4 + 0.7 * uniform01(rng), yaw = 360 * uniform01(rng);
        double x, y;
        if (!place(std::hypot(sx, sy) / 2, x, y)) continue;
        Material m;
        m.pattern = Material::Pattern::tiles;
        m.colour = random_colour(rng);
        m.colour2 = darker(m.colour, 0.6);
        m.cell_m = 0.1f;
        s.add_box(at(x, y, sz / 2, yaw), Vec3f(sx, sy, sz), s.add_material(m));
        tops.push_back({x, y, sz, std::min(sx, sy) / 2});
    }
    for (int k = 0; k < p.integer("cylinders"); ++k) {
        const double r = 0.1 + 0.2 * uniform01(rng), h = 0.3 + 1.2 * uniform01(rng);
        double x, y;
        if (!place(r, x, y)) continue;
        Material m;
        m.pattern = Material::Pattern::checker;
        m.colour = random_colour(rng);
        m.colour2 = darker(m.colour, 0.5);
        m.cell_m = 0.12f;
        s.add_cylinder(at(x, y, 0), static_cast<float>(r), static_cast<float>(h), 32,
                       s.add_material(m));
    }
    const auto objects = catalogue_mesh_list(p.str("objects"), "room_scan: objects", true);
    for (size_t k = 0; k < objects.size(); ++k) {
        const Mesh mesh = normalize_unit_sphere(*catalogue_mesh(objects[k]));
        const double size = 0.18 + 0.12 * uniform01(rng);  // bounding-sphere radius
        const double yaw = 360 * uniform01(rng);
        double x, y, z0 = 0.0, r = size;
        if (k < tops.size()) {
            x = tops[k].x, y = tops[k].y, z0 = tops[k].z;
        } else if (!place(size, x, y)) {
            continue;
        }
        (void)r;
        // Stand the mesh on its lowest vertex.
        float zmin = mesh.vertices[0].z();
        for (const auto& v : mesh.vertices) zmin = std::min(zmin, v.z());
        Pose T = at(x, y, z0 - zmin * size, yaw);
        T.linear() *= size;
        Material m;
        m.colour = random_colour(rng, 60, 220);
        s.add_mesh(mesh, T, s.add_material(m));
    }
    world->caster = std::make_unique<RayCaster>(s.mesh);
    return world;
}

// The params that shape the room (the cache key of room_world).
std::string layout_key(const Params& p) {
    json k = json::object();
    for (const char* name : {"room_width_m", "room_depth_m", "room_height_m", "boxes", "cylinders",
                             "objects", "layout_seed", "arm_radius_m", "pivot_x_m", "pivot_y_m"})
        k[name] = p.values().at(name);
    return k.dump();
}

int view_index(const std::string& item) {
    if (item.rfind("view_", 0) != 0) throw Error("room_scan: unknown item '" + item + "'");
    return std::stoi(item.substr(5));
}

std::string view_id(int i) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "view_%03d", i);
    return buf;
}

DatasetItem make_view(const Params& p, const std::string& item, uint64_t seed) {
    const int i = view_index(item);
    if (i < 0 || i >= p.integer("views")) throw Error("room_scan: no view " + item);
    const auto world = room_world(p);
    const Pose T = room_view_pose(p, i);
    return scan_item(
        "room_scan", item,
        scan_depth_camera(world->scene, *world->caster, room_camera(p), T, seed, sensor_threads()),
        T, world->scene.mesh, p);
}

}  // namespace

std::shared_ptr<const RoomWorld> room_world(const Params& p) {
    catalogue_mesh_list(p.str("objects"), "room_scan: objects", true);  // fails before building
    return cached_world<RoomWorld>(layout_key(p), [&] { return build_room(p); });
}

Pose room_view_pose(const Params& p, int view) {
    const double px = p.real("pivot_x_m"), py = p.real("pivot_y_m");
    const double pitch = p.real("pitch_deg") * kDeg;
    const Vec3d eye(px + p.real("arm_radius_m"), py, p.real("camera_height_m"));
    const Vec3d target = eye + Vec3d(std::cos(pitch), 0.0, std::sin(pitch));
    return yaw_about(view * p.real("step_deg"), px, py) * look_at(eye, target);
}

DepthCameraModel room_camera(const Params& p) {
    DepthCameraModel m;
    m.camera = PinholeCamera{}.scaled(p.real("image_scale"));
    m.noise = p.boolean("noise");
    m.sigma_z_coeff = p.real("sigma_z_coeff");
    m.disparity_step_px = p.real("disparity_step_px");
    m.flying_prob = p.real("flying_prob");
    m.max_incidence_deg = p.real("max_incidence_deg");
    m.min_range_m = p.real("min_range_m");
    m.max_range_m = p.real("max_range_m");
    m.projector_baseline_m = p.real("projector_baseline_m");
    m.dark_dropout = p.real("dark_dropout");
    m.dark_threshold = p.real("dark_threshold");
    m.grazing_dropout_deg = p.real("grazing_dropout_deg");
    m.depth_resolution_m = p.real("depth_resolution_m");
    m.invalid_left_px = static_cast<int>(p.integer("invalid_left_px"));
    m.invalid_right_px = static_cast<int>(p.integer("invalid_right_px"));
    return m;
}

namespace {

// The sensor's defaults are DepthCameraModel's (datasets/depth_camera.hpp), written once there.
const DepthCameraModel kCamera{};

PCB_REGISTER_GENERATOR(
    "room_scan",
    sequence_source(
        [](const Params& p) {
            std::vector<std::string> ids;
            for (int i = 0; i < p.integer("views"); ++i) ids.push_back(view_id(i));
            return ids;
        },
        make_view,
        [](const Params& p) {
            std::vector<Pose> poses;
            for (int i = 0; i < p.integer("views"); ++i) poses.push_back(room_view_pose(p, i));
            return poses;
        }),
    1,
    "a furnished, coloured room (floor, walls, posters, boxes, cylinders, catalogue meshes) seen "
    "by a Kinect-like depth camera (640x480, f = 580 px, 0.5-5 m, sigma_z = 1.425e-3 z^2, "
    "disparity quantised to 1/8 px over a 7.5 cm baseline, flying pixels at depth edges, no "
    "return beyond 80 deg incidence) on an arm turning step_deg about a vertical axis; items "
    "view_000.. in the camera frame (x right, y down, z forward) with colours; gt = the exact "
    "surface point of every return with its normal; pose = T_world_camera. Pair views in the "
    "manifest: \"pairs\": {\"gap\": 1}",
    param("views", 90, at_least(1), "number of views", "views"),
    param("step_deg", 4.0, in_range(-360.0, 360.0), "arm rotation between consecutive views",
          "deg"),
    param("image_scale", 1.0, in_open_closed(0.0, 4.0),
          "image size factor: 1 = 640x480, 0.5 = 320x240 (focal length scaled alike)"),
    param("noise", kCamera.noise,
          "sensor noise, disparity quantisation and flying pixels (false: exact depths)"),
    param("sigma_z_coeff", kCamera.sigma_z_coeff, at_least(0.0),
          "depth noise sigma_z = coeff * z^2", "1/m"),
    param("disparity_step_px", kCamera.disparity_step_px, at_least(0.0),
          "disparity quantisation step (0 = none); baseline 7.5 cm", "px"),
    param("flying_prob", kCamera.flying_prob, in_range(0.0, 1.0),
          "probability that a pixel at a depth edge (jump > 0.1 m to a 4-neighbour) returns a "
          "depth mixed between foreground and background"),
    param("max_incidence_deg", kCamera.max_incidence_deg, in_range(0.0, 90.0),
          "no return where the ray meets the surface at a larger angle to its normal", "deg"),
    param("min_range_m", kCamera.min_range_m, at_least(0.0), "nearest depth that returns", "m"),
    param("max_range_m", kCamera.max_range_m, positive(), "farthest depth that returns", "m"),
    added_later(
        param("projector_baseline_m", kCamera.projector_baseline_m, in_range(-1.0, 1.0),
              "IR projector offset along the camera's x axis (Kinect: 0.075; 0 = off): a pixel "
              "returns only where the projector sees its surface point too (a second ray cast), so "
              "depth edges cast a shadow band f*b*(1/z_near - 1/z_far) px wide",
              "m")),
    added_later(
        param("dark_dropout", kCamera.dark_dropout, in_range(0.0, 1.0),
              "chance that a black surface returns nothing, falling linearly to 0 at brightness "
              "dark_threshold (0 = off)")),
    added_later(
        param("dark_threshold", kCamera.dark_threshold, in_open_closed(0.0, 1.0),
              "brightness ((r+g+b)/3 / 255 of the surface colour) from which dark_dropout is 0")),
    added_later(param("grazing_dropout_deg", kCamera.grazing_dropout_deg, in_range(0.0, 90.0),
                      "incidence from which the chance of no return rises linearly to 1 at "
                      "max_incidence_deg (>= max_incidence_deg = off)",
                      "deg")),
    added_later(param("depth_resolution_m", kCamera.depth_resolution_m, at_least(0.0),
                      "returned depths rounded to this step (OpenNI: 0.001; 0 = off)", "m")),
    added_later(param("invalid_left_px", kCamera.invalid_left_px, at_least(0),
                      "image columns at the left edge that never return (0 = none)", "px")),
    added_later(param("invalid_right_px", kCamera.invalid_right_px, at_least(0),
                      "image columns at the right edge that never return (0 = none)", "px")),
    param("room_width_m", 6.0, positive(), "room extent along x", "m"),
    param("room_depth_m", 5.0, positive(), "room extent along y", "m"),
    param("room_height_m", 2.7, positive(), "floor to ceiling", "m"),
    param("boxes", 8, at_least(0), "boxes on the floor (catalogue objects stand on them)"),
    param("cylinders", 4, at_least(0), "cylinders on the floor"),
    param("objects", "bunny00,cow,elephant,camel", any(),
          "comma-separated catalogue meshes placed in the room (radius 0.18-0.3 m)"),
    param("layout_seed", 1, at_least(0), "seed of the room layout and colours (not the noise)"),
    param("arm_radius_m", 0.3, at_least(0.0), "camera distance from the rotation axis", "m"),
    param("pivot_x_m", 0.3, any(), "rotation axis x, from the room centre", "m"),
    param("pivot_y_m", -0.2, any(), "rotation axis y, from the room centre", "m"),
    param("camera_height_m", 1.2, positive(), "camera height above the floor", "m"),
    param("pitch_deg", -12.0, in_range(-89.0, 89.0),
          "camera pitch (negative looks down); the camera looks away from the axis", "deg"),
    param("input_normals", false, "give the input cloud the ground-truth normals"),
    param("with_mesh", false, "keep the room mesh (in the view's frame) as the item's mesh"));

}  // namespace
}  // namespace pcb
