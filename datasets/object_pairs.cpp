// object_pairs: ModelNet-like registration pairs on the catalogue meshes. Per mesh and pair
// index k, view A = a uniform surface sample of the (normalised) mesh, view B = an independent
// sample rotated by a random R; T_ab = R⁻¹ (datasets/rotated_pair.hpp builds the pair).

#include "core/error.hpp"
#include "core/hash.hpp"
#include "core/registry.hpp"
#include "datasets/catalogue.hpp"
#include "datasets/rotated_pair.hpp"
#include "datasets/sampling.hpp"

namespace pcb {
namespace {

constexpr const char* kDefaultMeshes = "armadillo,bull,bunny00,camel,cow,elephant,fandisk,hand";

std::vector<std::string> mesh_names(const Params& p) {
    const auto names = catalogue_mesh_list(p.str("meshes"), "object_pairs: meshes");
    if (names.empty()) throw Error("object_pairs: meshes is empty (expected catalogue names)");
    return names;
}

std::vector<std::string> items(const Params& p) {
    std::vector<std::string> out;
    for (const auto& name : mesh_names(p))
        for (int64_t k = 0; k < p.integer("pairs_per_mesh"); ++k)
            out.push_back(name + "/" + std::to_string(k));
    return out;
}

DatasetItem make_item(const Params& p, const std::string& item, uint64_t seed) {
    const auto slash = item.rfind('/');
    if (slash == std::string::npos) throw Error("object_pairs: bad item id '" + item + "'");
    const std::string name = item.substr(0, slash);
    std::shared_ptr<const Mesh> mesh = catalogue_mesh(name);
    if (p.boolean("normalize")) mesh = std::make_shared<const Mesh>(normalize_unit_sphere(*mesh));
    RotatedPairOptions o;
    o.mode = pair_mode_from_name(p.str("mode"));
    o.points = static_cast<size_t>(p.integer("points"));
    o.max_rotation_deg = p.real("max_rotation_deg");
    o.noise_sigma = p.real("noise_sigma");
    o.scan_sigma = p.real("scan_sigma");
    o.scan_outlier_fraction = p.real("scan_outlier_fraction");
    return make_rotated_pair(std::move(mesh), o, derive_seed(seed, item), item);
}

// The pair's defaults are RotatedPairOptions' (datasets/rotated_pair.hpp), written once there.
const RotatedPairOptions kPair{};

PCB_REGISTER_GENERATOR(
    "object_pairs", items_source(items, make_item), 1,
    "ModelNet-like registration pairs on CGAL catalogue meshes (package libcgal-demo): items "
    "'<mesh>/<k>'; A (target) = a uniform surface sample (with normals) or a structured-light "
    "scan (mode) of the mesh, B (source) = an independent sample or scan rotated by R about a "
    "uniformly random axis by an angle uniform in "
    "[0, max_rotation_deg]; T_ab = R^-1 maps B into A; gt = A's clean sample, mesh = the mesh "
    "in A's frame",
    param("meshes", kDefaultMeshes, any(), "comma-separated catalogue mesh names"),
    param("points", static_cast<int>(kPair.points), at_least(1), "points per view", "points"),
    param("normalize", true, "scale each mesh into the unit sphere about its vertex centroid"),
    param("max_rotation_deg", kPair.max_rotation_deg, in_range(0.0, 180.0),
          "largest rotation angle of B (180 = any rotation)", "deg"),
    param("noise_sigma", kPair.noise_sigma, at_least(0.0),
          "std of isotropic Gaussian noise added to both views", "mesh units"),
    param("pairs_per_mesh", 1, at_least(1), "pairs per mesh (each with its own samples and R)"),
    param("mode", pair_mode_names()[static_cast<size_t>(kPair.mode)].c_str(),
          one_of(pair_mode_names()),
          "how a view is made: sampled = uniform surface points (with normals); scanned = a "
          "structured-light scan from a random direction (partial overlap, noise along the ray "
          "x scan_sigma, outliers, holes, no normals)"),
    param("scan_sigma", kPair.scan_sigma, at_least(0.0),
          "scanned: noise along the ray, in bounding radii of the mesh"),
    param("scan_outlier_fraction", kPair.scan_outlier_fraction, in_range(0.0, 1.0),
          "scanned: outliers added, as a fraction of the returns"));

}  // namespace
}  // namespace pcb
