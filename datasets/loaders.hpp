// Helpers shared by the loaders of public dataset layouts (datasets/loader_*.cpp): path checks
// whose errors say what was expected where, sorted folder listings with glob patterns, a parser
// for poses files (KITTI 3x4 lines, 4x4 lines, optionally led by a file name), the KITTI
// calibration, an OFF reader that tolerates ModelNet's "OFF490 518 0" first line, and the
// seeds of loaders that sample (they ignore the run seed).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/io.hpp"
#include "core/params.hpp"
#include "core/types.hpp"

namespace pcb {

/// Throws pcb::Error "<who>: <path>: not found (expected <what>)" (or "not a folder" / "not a
/// file") unless `path` is an existing folder / regular file.
void require_dir(const std::string& path, const std::string& who, const std::string& what);
void require_file(const std::string& path, const std::string& who, const std::string& what);

/// The `non_finite` parameter of the loaders that read clouds: "reject" (default: a NaN or Inf
/// coordinate is an error naming the file and position) or "drop" (such points are skipped, e.g.
/// the invalid pixels of an organised Kinect PCD).
ParamSpec non_finite_param();
/// ReadOptions for a loader's resolved `non_finite` parameter.
ReadOptions cloud_read_options(const Params& p);

/// `path` when absolute, else `root`/`path`.
std::string path_under(const std::string& root, const std::string& path);

/// Comma-separated list, each entry trimmed of spaces, empty entries dropped.
std::vector<std::string> split_list(const std::string& text);

/// "<path>: line <N>: ", the prefix of every error about a line of a text file.
std::string line_prefix(const std::string& path, size_t line);

/// Tokens of one text line: '#' starts a comment; spaces, tabs, commas and '\r' separate.
std::vector<std::string> line_tokens(const std::string& line);

/// Parses a whole token as a finite double; false when it is not one.
bool parse_number(const std::string& token, double& value);

/// Shell-style match of a whole file name: '*' any run of characters, '?' one character.
bool glob_match(const std::string& pattern, const std::string& name);

/// Names (not paths) of the regular files directly in `dir` matching any of `patterns`, sorted
/// by byte order. The folder must exist (require_dir first).
std::vector<std::string> list_matching(const std::string& dir,
                                       const std::vector<std::string>& patterns);

/// Names of the sub-folders directly in `dir`, sorted.
std::vector<std::string> list_subdirs(const std::string& dir);

/// One pose of a poses file: `name` is empty unless the line starts with a file name.
struct PoseLine {
    std::string name;
    Pose pose = Pose::Identity();
    size_t line = 0;  // 1-based line number in the file
};

/// One pair of a 3DMatch / Redwood gt.log: fragments i and j and T_i_j (maps j into i).
struct GtLogPair {
    long long i = 0, j = 0;
    Pose T = Pose::Identity();  // T_i_j
    size_t line = 0;            // line of the "i j n" header
};

/// Reads a gt.log: blocks of a line "i j n" (non-negative integers) and the 4x4 matrix in 4
/// lines. Throws pcb::Error "<path>: line <N>: <what was expected>" for a malformed header, a
/// short or wrong row, a non-finite number, a matrix that is not rigid, a pair listed twice; and
/// "<path>: no pair ..." for a file without one.
std::vector<GtLogPair> read_gt_log(const std::string& path);

/// Reads a poses file: one pose per non-blank line ('#' starts a comment; numbers separated by
/// spaces, tabs or commas), each line 12 numbers (3x4 [R|t] row by row, KITTI) or 16 (4x4 row
/// by row, last row 0 0 0 1), optionally preceded by a file name; either every line has a name
/// or none has. Throws pcb::Error "<path>: line <N>: <what was expected>" for a wrong number
/// count, a token that is not a finite number, a bad last row, a non-rigid rotation
/// (|RᵀR − I| > 1e-4 or det < 0), mixed named and unnamed lines, a name given twice; and
/// "<path>: ..." for a file with no pose.
std::vector<PoseLine> read_poses_file(const std::string& path);

/// read_poses_file, kept in memory per (path, size, modification time) so that loaders building
/// one item per line do not parse the file once per item (thread-safe).
std::shared_ptr<const std::vector<PoseLine>> read_poses_file_cached(const std::string& path);

/// The pose of each file of `files` (sorted names) from a poses file read by read_poses_file:
/// unnamed lines are taken in order and their count must equal the file count; named lines
/// match a file by its full name or its stem, and every file needs exactly one. Errors name
/// the poses file, the line, and the folder `dir` that holds the files.
std::vector<Pose> poses_for_files(const std::vector<PoseLine>& lines, const std::string& path,
                                  const std::vector<std::string>& files, const std::string& dir);

/// T_cam0_velo from the `Tr:` line of a KITTI odometry calib.txt (12 numbers, 3x4 row-major).
Pose read_kitti_calib_tr(const std::string& path);

/// Seed of one item of a sampling loader: a function of the loader name, its `sample_seed`
/// parameter and the item id only (loaders ignore the run seed, so every run sees the same data).
uint64_t loader_item_seed(const std::string& loader, uint64_t sample_seed, const std::string& item);

}  // namespace pcb
