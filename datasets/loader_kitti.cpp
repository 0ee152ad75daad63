// kitti_odometry: the KITTI odometry benchmark layout (Geiger et al. 2012), as unpacked from
// data_odometry_velodyne.zip, data_odometry_calib.zip and data_odometry_poses.zip:
//   <root>/sequences/<NN>/velodyne/<NNNNNN>.bin   float32 x, y, z, reflectance per point
//   <root>/sequences/<NN>/calib.txt               'Tr:' line = T_cam0_velo (3x4, row-major)
//   <root>/poses/<NN>.txt                         line k = P_k = T_cam0(0)_cam0(k) (3x4)
// The pose of scan k is T_world_velo(k) = Tr⁻¹ · P_k · Tr: the world frame is the velodyne
// frame of scan 0. Sequences 11-21 have no poses file: their scans load as single clouds, and
// poses() (which pairing needs) fails saying so.
#include <algorithm>
#include <cctype>
#include <filesystem>

#include "core/error.hpp"
#include "core/io.hpp"
#include "core/registry.hpp"
#include "datasets/loaders.hpp"

namespace pcb {
namespace {

constexpr const char* kWho = "kitti_odometry";

struct Layout {
    std::string root, sequence, velodyne, calib, poses;
};

Layout layout(const Params& p) {
    Layout l;
    l.root = p.str("root");
    l.sequence = p.str("sequence");
    if (l.root.empty())
        throw Error(std::string(kWho) +
                    ": root is empty (expected the folder holding sequences/ and poses/)");
    if (l.sequence.empty() || l.sequence.find('/') != std::string::npos)
        throw Error(std::string(kWho) + ": sequence '" + l.sequence +
                    "' is not a sequence name (expected e.g. 00)");
    const std::string seq_dir = l.root + "/sequences/" + l.sequence;
    l.velodyne = seq_dir + "/velodyne";
    l.calib = seq_dir + "/calib.txt";
    l.poses = l.root + "/poses/" + l.sequence + ".txt";
    return l;
}

struct Scan {
    std::string id;  // file stem, "000000"
    size_t index = 0;
};

std::vector<Scan> scans(const Params& p, const Layout& l) {
    require_dir(l.root, kWho, "the KITTI odometry root holding sequences/ and poses/");
    require_dir(l.velodyne, kWho,
                "the scans <NNNNNN>.bin of sequence " + l.sequence + " (data_odometry_velodyne)");
    const int64_t first = p.integer("first"), last = p.integer("last"), step = p.integer("step");
    if (last >= 0 && last < first)
        throw Error(std::string(kWho) + ": last = " + std::to_string(last) + " < first = " +
                    std::to_string(first) + " (expected last >= first, or -1 for the end)");
    std::vector<Scan> out;
    for (const auto& name : list_matching(l.velodyne, {"*.bin"})) {
        const std::string stem = name.substr(0, name.size() - 4);
        if (stem.empty() || stem.size() > 9 ||
            !std::all_of(stem.begin(), stem.end(),
                         [](unsigned char c) { return std::isdigit(c) != 0; }))
            throw Error(std::string(kWho) + ": " + l.velodyne + "/" + name +
                        ": not a scan name (expected <NNNNNN>.bin, the scan number)");
        const auto index = static_cast<int64_t>(std::stoll(stem));
        if (index < first || (last >= 0 && index > last) || (index - first) % step != 0) continue;
        out.push_back({stem, static_cast<size_t>(index)});
    }
    if (out.empty())
        throw Error(std::string(kWho) + ": " + l.velodyne +
                    ": no scan <NNNNNN>.bin with number in [" + std::to_string(first) + ", " +
                    (last < 0 ? "end" : std::to_string(last)) + "] at step " +
                    std::to_string(step));
    return out;
}

bool has_poses(const Layout& l) { return std::filesystem::exists(l.poses); }

// T_world_velo of every scan, in order.
std::vector<Pose> scan_poses(const Layout& l, const std::vector<Scan>& list) {
    if (!has_poses(l))
        throw Error(std::string(kWho) + ": " + l.poses + ": not found: sequence " + l.sequence +
                    " has no ground-truth poses (the test sequences 11-21 have none); pairs and "
                    "poses need poses/<NN>.txt (data_odometry_poses)");
    require_file(l.calib, kWho,
                 "calib.txt of sequence " + l.sequence + " with the 'Tr:' line (T_cam0_velo)");
    const Pose tr = read_kitti_calib_tr(l.calib);
    const Pose tr_inv = tr.inverse();
    const auto shared = read_poses_file_cached(l.poses);
    const auto& lines = *shared;
    if (!lines.front().name.empty())
        throw Error(l.poses + ": line " + std::to_string(lines.front().line) +
                    ": expected 12 numbers (KITTI P_k, 3x4 row by row), found a name first");
    std::vector<Pose> out;
    out.reserve(list.size());
    for (const auto& s : list) {
        if (s.index >= lines.size())
            throw Error(l.poses + ": " + std::to_string(lines.size()) + " poses, but scan " + s.id +
                        " needs line " + std::to_string(s.index + 1) +
                        " (expected one pose per scan, scan k on line k + 1)");
        out.push_back(tr_inv * lines[s.index].pose * tr);
    }
    return out;
}

std::vector<std::string> items(const Params& p) {
    std::vector<std::string> ids;
    for (const auto& s : scans(p, layout(p))) ids.push_back(s.id);
    return ids;
}

std::vector<Pose> poses(const Params& p) {
    const Layout l = layout(p);
    return scan_poses(l, scans(p, l));
}

// The scan of item id `item` when it is a selected scan number (no folder listing: make() runs
// once per scan of sequences of thousands).
Scan selected_scan(const Params& p, const Layout& l, const std::string& item) {
    const bool digits =
        !item.empty() && item.size() <= 9 &&
        std::all_of(item.begin(), item.end(), [](unsigned char c) { return std::isdigit(c) != 0; });
    const int64_t first = p.integer("first"), last = p.integer("last"), step = p.integer("step");
    const int64_t index = digits ? static_cast<int64_t>(std::stoll(item)) : -1;
    if (!digits || index < first || (last >= 0 && index > last) || (index - first) % step != 0)
        throw Error(std::string(kWho) + ": '" + item + "' is not a selected scan of " + l.velodyne +
                    " (expected a scan number <NNNNNN> in [first, last] at step)");
    return {item, static_cast<size_t>(index)};
}

DatasetItem make_item(const Params& p, const std::string& item, uint64_t /*seed*/) {
    const Layout l = layout(p);
    const Scan scan = selected_scan(p, l, item);
    DatasetItem out;
    out.id = item;
    out.input = read_cloud(l.velodyne + "/" + item + ".bin", cloud_read_options(p));
    if (has_poses(l)) out.pose = scan_poses(l, {scan}).front();
    return out;
}

PCB_REGISTER_LOADER(
    kWho, sequence_source(items, make_item, poses), 1,
    "KITTI odometry loader: <root>/sequences/<sequence>/velodyne/<NNNNNN>.bin (float32 x y z "
    "reflectance; reflectance -> intensity), <root>/sequences/<sequence>/calib.txt ('Tr:' = "
    "T_cam0_velo), <root>/poses/<sequence>.txt (line k = camera-0 pose P_k, 3x4 row-major); "
    "items = scan numbers '000000'...; pose = T_world_velo = Tr^-1 * P_k * Tr (world = velodyne "
    "frame of scan 0); sequences without a poses file (11-21) load without poses and cannot be "
    "paired",
    param("root", "", any(), "folder holding sequences/ and poses/ (KITTI odometry dataset/)"),
    param("sequence", "00", any(), "sequence folder name, two digits (00-21)"),
    param("first", 0, at_least(0), "first scan number"),
    param("last", -1, at_least(-1), "last scan number, inclusive (-1 = the last scan)"),
    param("step", 1, at_least(1), "scan stride: every step-th scan from first"),
    non_finite_param());

}  // namespace
}  // namespace pcb
