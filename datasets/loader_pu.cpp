// pu_folder: the test folders of point-cloud upsampling benchmarks, matched by file stem:
//   <input_dir>/<stem>.xyz    sparse input (x y z [nx ny nz] per line)
//   <gt_dir>/<stem>.xyz       dense ground truth (optional)
//   <mesh_dir>/<stem>.off     the shape's mesh (optional; for NUC, point-to-surface distances)
// PU1K (Qian et al. 2021, PU-GCN) ships them as test/input_2048/input_2048/,
// test/input_2048/gt_8192/ and test/original_meshes/. PU-GAN (Li et al. 2019) ships the meshes
// as data/test/*.off; its 2048 -> 8192 point sets are generated from them (Grad-PU's
// prepare_pugan.py writes data/PU-GAN/test_pointcloud/input_2048_4X/{input_2048,gt_8192}/).
// Clouds and meshes are read as they are (no normalisation: they share one frame already).
#include <filesystem>

#include "core/error.hpp"
#include "core/io.hpp"
#include "core/registry.hpp"
#include "datasets/loaders.hpp"

namespace pcb {
namespace {

constexpr const char* kWho = "pu_folder";

std::string input_dir(const Params& p) {
    const std::string dir = p.str("input_dir");
    if (dir.empty())
        throw Error(std::string(kWho) + ": input_dir is empty (expected a folder of *.xyz inputs)");
    require_dir(dir, kWho, "the input point sets <stem>.xyz");
    return dir;
}

std::string matched(const std::string& dir, const std::string& stem, const std::string& ext,
                    const std::string& input, const char* what) {
    const std::string path = dir + "/" + stem + ext;
    if (!std::filesystem::is_regular_file(path))
        throw Error(std::string(kWho) + ": " + path + ": not found (expected the " + what +
                    " of input " + input + ", matched by file stem)");
    return path;
}

std::vector<std::string> items(const Params& p) {
    const std::string in = input_dir(p), gt = p.str("gt_dir"), mesh = p.str("mesh_dir");
    if (!gt.empty()) require_dir(gt, kWho, "the ground-truth point sets <stem>.xyz");
    if (!mesh.empty()) require_dir(mesh, kWho, "the meshes <stem>.off");
    std::vector<std::string> stems;
    for (const auto& name : list_matching(in, {"*.xyz"})) {
        const std::string stem = name.substr(0, name.size() - 4);
        if (!gt.empty()) matched(gt, stem, ".xyz", in + "/" + name, "ground truth");
        if (!mesh.empty()) matched(mesh, stem, ".off", in + "/" + name, "mesh");
        stems.push_back(stem);
    }
    if (stems.empty())
        throw Error(std::string(kWho) + ": " + in +
                    ": no *.xyz file (expected the "
                    "input point sets)");
    return stems;
}

DatasetItem make_item(const Params& p, const std::string& item, uint64_t /*seed*/) {
    const std::string in = input_dir(p), gt = p.str("gt_dir"), mesh = p.str("mesh_dir");
    const std::string input = in + "/" + item + ".xyz";
    require_file(input, kWho, "the input point set of item '" + item + "'");
    DatasetItem out;
    out.id = item;
    const ReadOptions read = cloud_read_options(p);
    out.input = read_cloud(input, read);
    if (!gt.empty()) out.gt = read_cloud(matched(gt, item, ".xyz", input, "ground truth"), read);
    if (!mesh.empty())
        out.mesh =
            std::make_shared<const Mesh>(read_mesh(matched(mesh, item, ".off", input, "mesh")));
    return out;
}

PCB_REGISTER_LOADER(
    kWho, items_source(items, make_item), 1,
    "upsampling test folders (PU-GAN / PU1K) loader: items = stems of <input_dir>/*.xyz; gt = "
    "<gt_dir>/<stem>.xyz, mesh = <mesh_dir>/<stem>.off (each optional, but when the folder is "
    "given every stem needs its file). PU1K: input_dir = PU1K/test/input_2048/input_2048, gt_dir "
    "= PU1K/test/input_2048/gt_8192, mesh_dir = PU1K/test/original_meshes. PU-GAN: mesh_dir = "
    "PU-GAN/data/test (the 27 test meshes), input_dir/gt_dir = the point sets generated from "
    "them, e.g. PU-GAN/test_pointcloud/input_2048_4X/input_2048 and .../gt_8192",
    param("input_dir", "", any(), "folder of the input point sets <stem>.xyz"),
    param("gt_dir", "", any(), "folder of the ground-truth point sets <stem>.xyz (empty = none)"),
    param("mesh_dir", "", any(), "folder of the meshes <stem>.off (empty = none)"),
    non_finite_param());

}  // namespace
}  // namespace pcb
