// upsample_shapes: the upsampling protocol of PU-GAN / paper 001 (docs/protocols.md B) on
// catalogue meshes. One item per shape (the item id is the shape name):
//   mesh  = the catalogue mesh normalised to the unit sphere (normalize_unit_sphere: vertex
//           centroid at the origin, farthest vertex at distance 1), kept for NUC and deviation;
//   gt    = gt_points Poisson-disk points on that mesh (sample_surface_poisson_disk: Yuksel's
//           weighted sample elimination, exact count), with the triangles' normals;
//   input = floor(gt_points / ratio) of the gt points, a uniformly random subset drawn without
//           replacement; then isotropic Gaussian noise of std noise_sigma on each coordinate;
//           then round(outlier_fraction · that count) outliers, uniform in the axis-aligned
//           bounding box of the normalised mesh enlarged by 10% about its centre (each side
//           1.1 times as long); finally the input is shuffled (seeded), so the outliers are not
//           told apart by their position in the cloud. With `normals` the input keeps the gt
//           normals (outliers get uniformly random unit normals); without, it has none.
// Independent seeded streams (derive_seed of the item seed with "gt", "input", "noise",
// "outliers", "shuffle"): the same seed gives the same gt and the same subset whatever the noise
// and outlier settings, so a noisy variant is the clean one displaced, plus outliers.
#include <algorithm>
#include <map>

#include "core/error.hpp"
#include "core/hash.hpp"
#include "core/memo.hpp"
#include "core/random.hpp"
#include "core/registry.hpp"
#include "datasets/catalogue.hpp"
#include "datasets/poisson_disk.hpp"
#include "datasets/sampling.hpp"

namespace pcb {
namespace {

constexpr const char* kDefaultShapes =
    "blade,turbine,camel,cow,elephant,elk,eight,fandisk,pig,armadillo,bunny00";

std::vector<std::string> shape_names(const Params& p) {
    auto names = catalogue_mesh_list(p.str("shapes"), "upsample_shapes.shapes");
    if (names.empty())
        throw ManifestError("upsample_shapes.shapes: empty (expected catalogue mesh names)");
    return names;
}

size_t input_count(const Params& p) {
    const auto n = static_cast<size_t>(p.integer("gt_points") / p.integer("ratio"));
    if (n == 0)
        throw ManifestError(
            "upsample_shapes: gt_points / ratio = " + std::to_string(p.integer("gt_points")) +
            " / " + std::to_string(p.integer("ratio")) + " leaves no input point");
    return n;
}

std::vector<std::string> items(const Params& p) {
    input_count(p);
    return shape_names(p);
}

std::shared_ptr<const Mesh> normalised_mesh(const std::string& name) {
    static Memo<std::string, Mesh> normalised(64);
    return normalised.get(name, [&] { return normalize_unit_sphere(*catalogue_mesh(name)); });
}

Vec3f random_unit(std::mt19937_64& rng) {
    for (;;) {
        const Vec3d v(normal01(rng), normal01(rng), normal01(rng));
        const double len = v.norm();
        if (len > 1e-12) return (v / len).cast<float>();
    }
}

DatasetItem make_item(const Params& p, const std::string& item, uint64_t seed) {
    const auto names = shape_names(p);
    if (std::find(names.begin(), names.end(), item) == names.end())
        throw Error("upsample_shapes: item '" + item + "' is not in shapes");
    const size_t n_gt = static_cast<size_t>(p.integer("gt_points"));
    const size_t n_in = input_count(p);
    const bool keep_normals = p.boolean("normals");
    DatasetItem out;
    out.id = item;
    out.mesh = normalised_mesh(item);

    PoissonDiskOptions po;
    po.init_factor = p.real("poisson_init_factor");
    po.with_normals = true;
    std::mt19937_64 gt_rng(derive_seed(seed, "gt"));
    out.gt = sample_surface_poisson_disk(*out.mesh, n_gt, gt_rng, po);

    // A uniform subset without replacement, in gt order.
    std::mt19937_64 input_rng(derive_seed(seed, "input"));
    const std::vector<size_t> index = random_subset_indices(n_gt, n_in, input_rng);
    Cloud input = out.gt.empty_like(n_in);
    for (size_t i : index) input.push_from(out.gt, i);
    if (!keep_normals) input.normals.clear();

    std::mt19937_64 noise_rng(derive_seed(seed, "noise"));
    add_gaussian_noise(input, p.real("noise_sigma"), noise_rng);

    const auto n_out =
        static_cast<size_t>(std::llround(p.real("outlier_fraction") * static_cast<double>(n_in)));
    if (n_out > 0) {
        Eigen::AlignedBox3d box;
        for (const auto& v : out.mesh->vertices) box.extend(v.cast<double>());
        const Vec3d c = box.center(), half = 0.55 * box.sizes();
        const Vec3d lo = c - half, size = 2.0 * half;
        std::mt19937_64 rng(derive_seed(seed, "outliers"));
        for (size_t k = 0; k < n_out; ++k) {
            Vec3d q;
            for (int d = 0; d < 3; ++d) q[d] = lo[d] + uniform01(rng) * size[d];
            input.points.push_back(q.cast<float>());
            if (keep_normals) input.normals.push_back(random_unit(rng));
        }
    }

    std::mt19937_64 shuffle_rng(derive_seed(seed, "shuffle"));
    const size_t m = input.size();
    for (size_t k = 0; k + 1 < m; ++k) {
        const size_t j = k + uniform_index(shuffle_rng, m - k);
        std::swap(input.points[k], input.points[j]);
        if (keep_normals) std::swap(input.normals[k], input.normals[j]);
    }
    out.input = std::move(input);
    return out;
}

// The sample elimination's default is PoissonDiskOptions' (datasets/poisson_disk.hpp), written
// once there.
const PoissonDiskOptions kPoisson{};

PCB_REGISTER_GENERATOR(
    "upsample_shapes", items_source(items, make_item), 1,
    "PU-GAN-style upsampling data on CGAL catalogue meshes (package libcgal-demo), one item per "
    "shape: gt = Poisson-disk points (exact count, normals) on the mesh normalised to the unit "
    "sphere, input = a seeded uniform subset of gt_points/ratio of them, optionally with Gaussian "
    "noise and outliers; the normalised mesh is kept for NUC and deviation",
    param("shapes", kDefaultShapes, any(),
          "comma-separated catalogue mesh names, one item each (pcbench list datasets lists "
          "the catalogue)"),
    param("gt_points", 8192, at_least(1),
          "ground-truth points per shape: Poisson-disk (Yuksel's sample elimination) on the "
          "normalised mesh",
          "points"),
    param("ratio", 4, at_least(1),
          "upsampling ratio: the input is floor(gt_points / ratio) gt points, a uniformly random "
          "subset without replacement"),
    param("noise_sigma", 0.0, at_least(0.0),
          "std of isotropic Gaussian noise added to each input coordinate (the mesh is "
          "normalised to the unit sphere)",
          "unit-sphere units"),
    param("outlier_fraction", 0.0, in_range(0.0, 1.0),
          "outliers added to the input, as a fraction of its count (rounded): uniform in the "
          "mesh's bounding box enlarged by 10% about its centre; the input is then shuffled"),
    param("normals", false,
          "keep the ground-truth normals on the input (outliers get random unit normals)"),
    param("poisson_init_factor", kPoisson.init_factor, at_least(1.0),
          "initial uniform samples per gt point for the sample elimination (Open3D's "
          "init_factor)"));

}  // namespace
}  // namespace pcb
