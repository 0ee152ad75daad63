// mesh_sample: N seeded points sampled uniformly (by area) from a catalogue mesh, with optional
// isotropic Gaussian noise; the ground truth is a second, clean, independently seeded sample of
// gt_points points, and the mesh itself. One item per generator configuration (the mesh name).
#include "core/hash.hpp"
#include "core/registry.hpp"
#include "datasets/catalogue.hpp"
#include "datasets/sampling.hpp"

namespace pcb {
namespace {

DatasetItem make_item(const Params& p, const std::string& item, uint64_t seed) {
    DatasetItem out;
    out.id = item;
    auto mesh = catalogue_mesh(p.str("mesh"));
    if (p.boolean("normalize")) mesh = std::make_shared<const Mesh>(normalize_unit_sphere(*mesh));
    std::mt19937_64 input_rng(derive_seed(seed, "input"));
    out.input =
        sample_surface_uniform(*mesh, static_cast<size_t>(p.integer("points")), input_rng, true);
    std::mt19937_64 noise_rng(derive_seed(seed, "noise"));
    add_gaussian_noise(out.input, p.real("noise_sigma"), noise_rng);
    std::mt19937_64 gt_rng(derive_seed(seed, "gt"));
    out.gt =
        sample_surface_uniform(*mesh, static_cast<size_t>(p.integer("gt_points")), gt_rng, true);
    out.mesh = mesh;
    return out;
}

PCB_REGISTER_GENERATOR(
    "mesh_sample",
    items_source([](const Params& p) { return std::vector<std::string>{p.str("mesh")}; },
                 make_item),
    1,
    "points sampled uniformly from a mesh of the CGAL catalogue (package libcgal-demo), plus "
    "Gaussian noise; ground truth = a clean sample and the mesh",
    param("mesh", "bunny00", catalogue_mesh_name(), "catalogue mesh name"),
    param("points", 2048, at_least(1), "input points", "points"),
    param("gt_points", 8192, at_least(1), "ground-truth points (a separate clean sample)",
          "points"),
    param("noise_sigma", 0.0, at_least(0.0), "std of isotropic Gaussian noise on the input",
          "mesh units"),
    param("normalize", false, "scale the mesh into the unit sphere about its vertex centroid"));

}  // namespace
}  // namespace pcb
