// fragments_3dmatch: registration pairs of 3DMatch (Zeng et al. 2017) / Redwood (Choi et al.
// 2015) fragments: <root>/cloud_bin_<N>.ply and a gt.log of the pairs (redwood-data.org
// "Trajectory File (.log) Format": per pair a line "i j n" (fragment ids, n = fragment count)
// then the 4x4 matrix M in four lines). In the 3DMatch geometric registration benchmark the
// fragments of a scene are in <scene>/ and its gt.log in <scene>-evaluation/ (gt_log =
// ../<scene>-evaluation/gt.log).
//
// Direction of M: it maps fragment j's points into fragment i's frame (M = T_i_j). Open3D's
// examples/python/benchmark/benchmark_ransac.py registers source = cloud_bin_i onto target =
// cloud_bin_j and writes "i j n" with the inverse of the source->target result "to comply with
// redwood-data.org/indoor/fileformat.html"; FCGF (scripts/benchmark_util.py) does the same, and
// its 3DMatch evaluation applies inv(M) to fragment i to land on fragment j. So here
// A (target, `input`) = cloud_bin_i, B (source, `input_b`) = cloud_bin_j, T_ab = M.
#include <filesystem>
#include <map>
#include <sstream>

#include "core/error.hpp"
#include "core/fs.hpp"
#include "core/io.hpp"
#include "core/pose_io.hpp"
#include "core/registry.hpp"
#include "datasets/loaders.hpp"

namespace pcb {
namespace {

constexpr const char* kWho = "fragments_3dmatch";

std::string fragment_path(const std::string& root, long long id) {
    return root + "/cloud_bin_" + std::to_string(id) + ".ply";
}

std::string item_id(const GtLogPair& p) { return std::to_string(p.i) + "-" + std::to_string(p.j); }

struct Listing {
    std::string root, log;
    std::vector<GtLogPair> pairs;
};

Listing listing(const Params& p) {
    Listing l;
    l.root = p.str("root");
    if (l.root.empty())
        throw Error(std::string(kWho) + ": root is empty (expected the folder of cloud_bin_*.ply)");
    require_dir(l.root, kWho, "a folder of fragments cloud_bin_<N>.ply");
    l.log = path_under(l.root, p.str("gt_log"));
    require_file(l.log, kWho, "the ground-truth pairs file gt.log ('i j n' + 4x4 per pair)");
    l.pairs = read_gt_log(l.log);
    for (const auto& pair : l.pairs)
        for (const long long id : {pair.i, pair.j})
            if (!std::filesystem::is_regular_file(fragment_path(l.root, id)))
                throw Error(line_prefix(l.log, pair.line) + "pair " + std::to_string(pair.i) + " " +
                            std::to_string(pair.j) + " needs " + fragment_path(l.root, id) +
                            ", which is not found (expected the fragment cloud_bin_" +
                            std::to_string(id) + ".ply in root)");
    return l;
}

std::vector<std::string> items(const Params& p) {
    std::vector<std::string> ids;
    for (const auto& pair : listing(p).pairs) ids.push_back(item_id(pair));
    return ids;
}

DatasetItem make_item(const Params& p, const std::string& item, uint64_t /*seed*/) {
    const Listing l = listing(p);
    for (const auto& pair : l.pairs) {
        if (item_id(pair) != item) continue;
        DatasetItem out;
        out.id = item;
        const ReadOptions read = cloud_read_options(p);
        out.input = read_cloud(fragment_path(l.root, pair.i), read);
        out.input_b =
            std::make_shared<const Cloud>(read_cloud(fragment_path(l.root, pair.j), read));
        out.T_ab = pair.T;
        return out;
    }
    throw Error(std::string(kWho) + ": pair '" + item + "' is not listed in " + l.log);
}

PCB_REGISTER_LOADER(
    kWho, items_source(items, make_item), 1,
    "3DMatch / Redwood fragment pairs loader: <root>/cloud_bin_<N>.ply and a gt.log (per pair a "
    "line 'i j n', then the 4x4 matrix M in 4 lines; M maps fragment j into fragment i's frame, "
    "as written by Open3D's and FCGF's 3DMatch benchmarks); items 'i-j' = the pairs of gt.log in "
    "file order; A (target, input) = cloud_bin_i, B (source, input_b) = cloud_bin_j, T_ab = M. "
    "3DMatch benchmark layout: root = <scene>, gt_log = ../<scene>-evaluation/gt.log",
    param("root", "", any(), "folder holding the fragments cloud_bin_<N>.ply"),
    param("gt_log", "gt.log", any(),
          "ground-truth pairs file (relative paths are taken under root)"),
    non_finite_param());

}  // namespace
}  // namespace pcb
