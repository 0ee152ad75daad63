// Synthetic scenes for the sensor models: one world-frame triangle mesh built from boxes,
// cylinders, spheres and catalogue meshes, every triangle tagged with a material that gives the
// colour a camera sees and the reflectance a LiDAR reports.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "core/memo.hpp"
#include "core/types.hpp"

namespace pcb {

struct Material {
    enum class Pattern { plain, checker, tiles };
    Rgb8 colour{160, 160, 160};
    Rgb8 colour2{90, 90, 90};  // checker: the other square; tiles: the far end of the blend
    Pattern pattern = Pattern::plain;
    float cell_m = 0.25f;      // checker square / tile edge (world units)
    float reflectance = 0.5f;  // LiDAR intensity in [0, 1]
};

struct Scene {
    Mesh mesh;                       // world frame
    std::vector<uint16_t> material;  // per triangle, index into materials
    std::vector<Material> materials;

    uint16_t add_material(const Material& m);
    /// Axis-aligned box of edge lengths `size` centred at the origin of frame T (world <- box).
    void add_box(const Pose& T, const Vec3f& size, uint16_t material);
    /// Closed cylinder along +z of frame T from z = 0 to `height`, `segments` sides.
    void add_cylinder(const Pose& T, float radius, float height, int segments, uint16_t material);
    /// Sphere of `radius` about the origin of T: an icosphere subdivided `subdivisions` times.
    void add_sphere(const Pose& T, float radius, int subdivisions, uint16_t material);
    /// A copy of `m` with its vertices mapped by T.
    void add_mesh(const Mesh& m, const Pose& T, uint16_t material);

    /// Colour of the surface of `triangle` at world point p (patterns are evaluated in world
    /// coordinates, so a surface looks the same from every view).
    Rgb8 colour_at(uint32_t triangle, const Vec3f& p) const;
    float reflectance_of(uint32_t triangle) const {
        return materials[material[triangle]].reflectance;
    }
};

/// A generator's world (scene + ray caster) for `key`, built by `build()` once per process and
/// shared by every view; the 4 most recently used are kept (one memo per World type).
template <class World, class Build>
std::shared_ptr<const World> cached_world(const std::string& key, Build build) {
    static Memo<std::string, World> worlds(4);
    return worlds.get_shared(key, [&]() -> std::shared_ptr<const World> { return build(); });
}

/// The colour a + w·(b − a), channels rounded to nearest.
Rgb8 blend(const Rgb8& a, const Rgb8& b, double w);

/// Rotation about the world z axis by `deg` degrees about the vertical line through (x, y).
Pose yaw_about(double deg, double x = 0.0, double y = 0.0);

}  // namespace pcb
