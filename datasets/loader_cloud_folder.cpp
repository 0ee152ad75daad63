// cloud_folder: any folder of clouds (PLY, PCD, XYZ, ... by extension, see core/io.hpp), sorted
// by file name, optionally with a poses file (datasets/loaders.hpp read_poses_file): one line
// per cloud of 12 numbers (3x4 [R|t], KITTI style) or 16 (4x4), in sorted file order, or lines
// led by the file name (with or without extension). A pose is T_world_view of that cloud.
#include <algorithm>
#include <filesystem>

#include "core/error.hpp"
#include "core/io.hpp"
#include "core/registry.hpp"
#include "datasets/loaders.hpp"

namespace pcb {
namespace {

constexpr const char* kWho = "cloud_folder";

struct Folder {
    std::string root, poses;  // poses: "" when none
    std::vector<std::string> files;
};

Folder folder(const Params& p) {
    Folder f;
    f.root = p.str("root");
    if (f.root.empty())
        throw Error(std::string(kWho) + ": root is empty (expected a folder of cloud files)");
    require_dir(f.root, kWho, "a folder of cloud files matching '" + p.str("pattern") + "'");
    const auto patterns = split_list(p.str("pattern"));
    if (patterns.empty())
        throw Error(std::string(kWho) + ": pattern is empty (expected e.g. *.ply,*.pcd)");
    f.poses = path_under(f.root, p.str("poses"));
    std::error_code ec;
    for (auto& name : list_matching(f.root, patterns))
        if (f.poses.empty() || !std::filesystem::equivalent(f.root + "/" + name, f.poses, ec))
            f.files.push_back(std::move(name));  // the poses file is never a cloud
    if (f.files.empty())
        throw Error(std::string(kWho) + ": " + f.root + ": no file matches '" + p.str("pattern") +
                    "' (expected cloud files)");
    if (!f.poses.empty())
        require_file(f.poses, kWho,
                     "a poses file: one line of 12 or 16 numbers per cloud, optionally led by the "
                     "file name");
    return f;
}

std::vector<Pose> folder_poses(const Folder& f) {
    return poses_for_files(*read_poses_file_cached(f.poses), f.poses, f.files, f.root);
}

std::vector<std::string> items(const Params& p) {
    const Folder f = folder(p);
    if (!f.poses.empty()) folder_poses(f);  // a malformed poses file fails before any run
    return f.files;
}

std::vector<Pose> poses(const Params& p) {
    const Folder f = folder(p);
    if (f.poses.empty())
        throw Error(std::string(kWho) + ": " + f.root +
                    ": no poses file given (param poses): pairs and poses need one");
    return folder_poses(f);
}

DatasetItem make_item(const Params& p, const std::string& item, uint64_t /*seed*/) {
    const Folder f = folder(p);
    const auto it = std::find(f.files.begin(), f.files.end(), item);
    if (it == f.files.end())
        throw Error(std::string(kWho) + ": '" + item + "' is not a matching cloud file in " +
                    f.root);
    DatasetItem out;
    out.id = item;
    out.input = read_cloud(f.root + "/" + item, cloud_read_options(p));
    if (!f.poses.empty()) out.pose = folder_poses(f)[static_cast<size_t>(it - f.files.begin())];
    return out;
}

PCB_REGISTER_LOADER(
    kWho, sequence_source(items, make_item, poses), 1,
    "folder of clouds loader: items = the files of <root> matching pattern, sorted by name "
    "(format by extension: .ply .pcd .xyz .txt .bin); optional poses file (T_world_view per "
    "cloud): one line per cloud of 12 numbers (3x4 [R|t] row by row, KITTI) or 16 (4x4 row by "
    "row), in sorted file order, or lines led by the file name; '#' comments",
    param("root", "", any(), "folder holding the cloud files"), non_finite_param(),
    param("pattern", "*.ply,*.pcd,*.xyz", any(),
          "comma-separated file-name globs (* and ?) selecting the clouds"),
    param("poses", "", any(),
          "poses file (relative paths are taken under root; empty = no poses)"));

}  // namespace
}  // namespace pcb
