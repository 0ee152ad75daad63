// modelnet40: the ModelNet40 mesh layout (Wu et al. 2015, ModelNet40.zip):
//   <root>/<class>/<split>/<class>_<NNNN>.off     split = train | test
// Items '<class>/<stem>' (classes sorted, shapes sorted, the first per_class of each). The mesh is
// sampled uniformly (area-weighted, with normals), optionally after scaling into the unit sphere;
// with pairs=true the item is a rotated pair as object_pairs builds it (datasets/rotated_pair.hpp).
// Many ModelNet .off files glue the counts to the keyword ("OFF490 518 0"); core read_mesh
// reads those. The samples depend on (params, item) only: sample_seed, not the run seed.
#include <algorithm>
#include <filesystem>

#include "core/error.hpp"
#include "core/hash.hpp"
#include "core/io.hpp"
#include "core/random.hpp"
#include "core/registry.hpp"
#include "datasets/loaders.hpp"
#include "datasets/rotated_pair.hpp"
#include "datasets/sampling.hpp"

namespace pcb {
namespace {

constexpr const char* kWho = "modelnet40";

std::string root_of(const Params& p) {
    const std::string root = p.str("root");
    if (root.empty())
        throw Error(std::string(kWho) +
                    ": root is empty (expected the ModelNet40 folder of <class>/<split>/*.off)");
    require_dir(root, kWho, "the ModelNet40 folder holding <class>/" + p.str("split") + "/*.off");
    return root;
}

std::vector<std::string> items(const Params& p) {
    const std::string root = root_of(p), split = p.str("split");
    std::vector<std::string> classes = split_list(p.str("classes"));
    if (classes.empty()) {
        for (const auto& c : list_subdirs(root))
            if (std::filesystem::is_directory(root + "/" + c + "/" + split)) classes.push_back(c);
        if (classes.empty())
            throw Error(std::string(kWho) + ": " + root + ": no class folder with a " + split +
                        "/ sub-folder (expected <root>/<class>/" + split + "/*.off)");
    }
    std::vector<std::string> out;
    for (const auto& c : classes) {
        const std::string dir = root + "/" + c + "/" + split;
        require_dir(dir, kWho, "the " + split + " shapes *.off of class '" + c + "'");
        auto shapes = list_matching(dir, {"*.off"});
        if (shapes.empty())
            throw Error(std::string(kWho) + ": " + dir + ": no *.off file (expected the " + split +
                        " shapes of class '" + c + "')");
        const auto keep = p.integer("per_class");
        if (keep > 0 && shapes.size() > static_cast<size_t>(keep))
            shapes.resize(static_cast<size_t>(keep));
        for (const auto& s : shapes) out.push_back(c + "/" + s.substr(0, s.size() - 4));
    }
    return out;
}

DatasetItem make_item(const Params& p, const std::string& item, uint64_t /*seed*/) {
    const auto slash = item.find('/');
    if (slash == std::string::npos)
        throw Error(std::string(kWho) + ": bad item id '" + item + "' (expected <class>/<stem>)");
    const std::string path = root_of(p) + "/" + item.substr(0, slash) + "/" + p.str("split") + "/" +
                             item.substr(slash + 1) + ".off";
    std::shared_ptr<const Mesh> mesh = std::make_shared<const Mesh>(read_mesh(path));
    if (p.boolean("normalize")) mesh = std::make_shared<const Mesh>(normalize_unit_sphere(*mesh));
    const uint64_t seed =
        loader_item_seed(kWho, static_cast<uint64_t>(p.integer("sample_seed")), item);
    RotatedPairOptions o;
    o.points = static_cast<size_t>(p.integer("points"));
    o.max_rotation_deg = p.real("max_rotation_deg");
    o.noise_sigma = p.real("noise_sigma");
    if (p.boolean("pairs")) return make_rotated_pair(std::move(mesh), o, seed, item);
    DatasetItem out;
    out.id = item;
    out.gt = make_view(*mesh, o, derive_seed(seed, "view_a"));
    out.input = out.gt;
    if (o.noise_sigma > 0.0) {
        std::mt19937_64 noise(derive_seed(seed, "noise_a"));
        add_gaussian_noise(out.input, o.noise_sigma, noise);
    }
    out.mesh = std::move(mesh);
    return out;
}

// The sampling and pair defaults are RotatedPairOptions' (datasets/rotated_pair.hpp), written
// once there.
const RotatedPairOptions kPair{};

PCB_REGISTER_LOADER(
    kWho, items_source(items, make_item), 1,
    "ModelNet40 loader: <root>/<class>/<split>/<class>_<NNNN>.off (ModelNet40.zip; 'OFF' glued "
    "to the counts line is accepted); items '<class>/<stem>'; input = points uniform on the "
    "(unit-sphere normalised) mesh with normals, gt = the clean sample, mesh = the mesh; with "
    "pairs=true a rotated pair as in object_pairs: B = an independent sample rotated by R, T_ab "
    "= R^-1; samples and R come from sample_seed and the item id, not the run seed",
    param("root", "", any(), "ModelNet40 folder holding one sub-folder per class"),
    param("split", "test", one_of({"train", "test"}), "which split sub-folder to read"),
    param("classes", "", any(), "comma-separated class names (empty = every class folder)"),
    param("per_class", 0, at_least(0),
          "at most this many shapes per class, the first by name "
          "(0 = all)"),
    param("points", static_cast<int>(kPair.points), at_least(1), "points sampled per view",
          "points"),
    param("normalize", true, "scale each mesh into the unit sphere about its vertex centroid"),
    param("pairs", false, "make each item a rotated pair (registration) instead of one cloud"),
    param("max_rotation_deg", kPair.max_rotation_deg, in_range(0.0, 180.0),
          "pairs: largest rotation angle of B (180 = any rotation)", "deg"),
    param("noise_sigma", kPair.noise_sigma, at_least(0.0),
          "std of isotropic Gaussian noise on the input(s)", "mesh units"),
    param("sample_seed", 0, at_least(0), "seed of the samples, noise and rotations"));

}  // namespace
}  // namespace pcb
