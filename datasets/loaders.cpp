#include "datasets/loaders.hpp"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <sstream>
#include <tuple>

#include "core/error.hpp"
#include "core/fs.hpp"
#include "core/hash.hpp"
#include "core/io.hpp"
#include "core/memo.hpp"
#include "core/pose_io.hpp"

namespace pcb {

namespace fs = std::filesystem;

std::string line_prefix(const std::string& path, size_t line) {
    return path + ": line " + std::to_string(line) + ": ";
}

std::vector<std::string> line_tokens(const std::string& text) {
    std::string line = text;
    if (const auto hash = line.find('#'); hash != std::string::npos) line.resize(hash);
    for (char& c : line)
        if (c == ',' || c == '\t' || c == '\r') c = ' ';
    std::vector<std::string> out;
    std::istringstream in(line);
    std::string tok;
    while (in >> tok) out.push_back(tok);
    return out;
}

bool parse_number(const std::string& tok, double& value) {
    if (tok.empty()) return false;
    char* end = nullptr;
    errno = 0;
    value = std::strtod(tok.c_str(), &end);
    return end == tok.c_str() + tok.size() && errno != ERANGE && std::isfinite(value);
}

void require_dir(const std::string& path, const std::string& who, const std::string& what) {
    std::error_code ec;
    if (!fs::is_directory(path, ec))
        throw Error(who + ": " + path + ": " +
                    (fs::exists(path, ec) ? "not a folder" : "not found") + " (expected " + what +
                    ")");
}

void require_file(const std::string& path, const std::string& who, const std::string& what) {
    std::error_code ec;
    if (!fs::is_regular_file(path, ec))
        throw Error(who + ": " + path + ": " +
                    (!fs::exists(path, ec)        ? "not found"
                     : fs::is_directory(path, ec) ? "a folder, not a file"
                                                  : "not a regular file") +
                    " (expected " + what + ")");
}

namespace {

// A non-negative whole number that fits a long long (the range is checked before the cast: a
// cast of 1.8e41 is undefined behaviour, found by fuzz/fuzz_gt_log).
bool parse_index(const std::string& tok, long long& v) {
    double d = 0.0;
    if (!parse_number(tok, d) || d < 0 || d >= 9.2e18 || d != std::floor(d)) return false;
    v = static_cast<long long>(d);
    return true;
}

}  // namespace

std::vector<GtLogPair> read_gt_log(const std::string& path) {
    std::istringstream in(read_file(path));
    std::vector<GtLogPair> out;
    std::map<std::pair<long long, long long>, size_t> seen;
    size_t line = 0;
    std::string raw;
    auto next = [&](std::vector<std::string>& tok) {  // next line with content
        while (std::getline(in, raw)) {
            ++line;
            tok = line_tokens(raw);
            if (!tok.empty()) return true;
        }
        return false;
    };
    std::vector<std::string> tok;
    while (next(tok)) {
        GtLogPair pair;
        pair.line = line;
        long long n = 0;
        if (tok.size() != 3 || !parse_index(tok[0], pair.i) || !parse_index(tok[1], pair.j) ||
            !parse_index(tok[2], n))
            throw Error(line_prefix(path, line) +
                        "expected a pair header 'i j n' (3 non-negative integers: the fragment "
                        "ids and the fragment count)");
        Eigen::Matrix4d m;
        for (int r = 0; r < 4; ++r) {
            if (!next(tok))
                throw Error(line_prefix(path, line + 1) + "unexpected end of file: expected row " +
                            std::to_string(r + 1) + " of the 4x4 matrix of pair " +
                            std::to_string(pair.i) + " " + std::to_string(pair.j) + " (line " +
                            std::to_string(pair.line) + ")");
            if (tok.size() != 4)
                throw Error(line_prefix(path, line) + "expected 4 numbers (row " +
                            std::to_string(r + 1) + " of a 4x4 matrix), found " +
                            std::to_string(tok.size()));
            for (int c = 0; c < 4; ++c)
                if (!parse_number(tok[static_cast<size_t>(c)], m(r, c)))
                    throw Error(line_prefix(path, line) + "expected a finite number, found '" +
                                tok[static_cast<size_t>(c)] + "'");
        }
        if (const std::string problem = rigid_problem(m); !problem.empty())
            throw Error(line_prefix(path, pair.line) + "pair " + std::to_string(pair.i) + " " +
                        std::to_string(pair.j) + ": " + problem + " (expected a rigid transform)");
        pair.T.matrix() = m;
        const auto [it, fresh] = seen.emplace(std::make_pair(pair.i, pair.j), pair.line);
        if (!fresh)
            throw Error(line_prefix(path, pair.line) + "pair " + std::to_string(pair.i) + " " +
                        std::to_string(pair.j) + " is listed twice (first at line " +
                        std::to_string(it->second) + ")");
        out.push_back(pair);
    }
    if (out.empty()) throw Error(path + ": no pair (expected blocks of 'i j n' and a 4x4 matrix)");
    return out;
}

ParamSpec non_finite_param() {
    return param("non_finite", "reject", one_of({"reject", "drop"}),
                 "points with a NaN or Inf coordinate: reject = the read fails naming the file "
                 "and position; drop = they are skipped (invalid pixels of an organised depth "
                 "image)");
}

ReadOptions cloud_read_options(const Params& p) {
    ReadOptions o;
    o.non_finite = non_finite_policy(p.str("non_finite"));
    return o;
}

std::string path_under(const std::string& root, const std::string& path) {
    if (path.empty() || fs::path(path).is_absolute()) return path;
    return (fs::path(root) / path).string();
}

std::vector<std::string> split_list(const std::string& text) {
    std::vector<std::string> out;
    std::string item;
    std::istringstream in(text);
    while (std::getline(in, item, ',')) {
        const auto b = item.find_first_not_of(" \t");
        if (b == std::string::npos) continue;
        const auto e = item.find_last_not_of(" \t");
        out.push_back(item.substr(b, e - b + 1));
    }
    return out;
}

bool glob_match(const std::string& pattern, const std::string& name) {
    // Iterative matcher with one backtrack point for the last '*' (linear in practice).
    size_t p = 0, n = 0, star = std::string::npos, mark = 0;
    while (n < name.size()) {
        if (p < pattern.size() && (pattern[p] == '?' || pattern[p] == name[n])) {
            ++p, ++n;
        } else if (p < pattern.size() && pattern[p] == '*') {
            star = p++, mark = n;
        } else if (star != std::string::npos) {
            p = star + 1, n = ++mark;
        } else {
            return false;
        }
    }
    while (p < pattern.size() && pattern[p] == '*') ++p;
    return p == pattern.size();
}

std::vector<std::string> list_matching(const std::string& dir,
                                       const std::vector<std::string>& patterns) {
    std::vector<std::string> names;
    std::error_code ec;
    for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
        if (!it->is_regular_file(ec)) continue;
        const std::string name = it->path().filename().string();
        if (is_atomic_temp_name(name)) continue;
        for (const auto& pat : patterns)
            if (glob_match(pat, name)) {
                names.push_back(name);
                break;
            }
    }
    if (ec) throw Error(dir + ": cannot list the folder: " + ec.message());
    std::sort(names.begin(), names.end());
    return names;
}

std::vector<std::string> list_subdirs(const std::string& dir) {
    std::vector<std::string> names;
    std::error_code ec;
    for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec))
        if (it->is_directory(ec)) names.push_back(it->path().filename().string());
    if (ec) throw Error(dir + ": cannot list the folder: " + ec.message());
    std::sort(names.begin(), names.end());
    return names;
}

std::vector<PoseLine> read_poses_file(const std::string& path) {
    std::istringstream in(read_file(path));
    std::vector<PoseLine> out;
    std::map<std::string, size_t> seen;  // name -> line
    std::string text;
    size_t line = 0;
    for (std::string raw; std::getline(in, raw);) {
        ++line;
        const auto tok = line_tokens(raw);
        if (tok.empty()) continue;
        double first = 0.0;
        const bool named = !parse_number(tok[0], first);
        if (!out.empty() && named != !out.front().name.empty())
            throw Error(line_prefix(path, line) +
                        (named ? "starts with a file name, but line " +
                                     std::to_string(out.front().line) + " does not"
                               : "has no file name, but line " + std::to_string(out.front().line) +
                                     " starts with one") +
                        " (either every line starts with a file name or none does)");
        const size_t skip = named ? 1 : 0;
        const size_t count = tok.size() - skip;
        if (count != 12 && count != 16)
            throw Error(line_prefix(path, line) + "expected " + (named ? "a file name and " : "") +
                        "12 numbers (a 3x4 [R|t] row by row) or 16 (a 4x4 matrix row by row), "
                        "found " +
                        std::to_string(count) + " value" + (count == 1 ? "" : "s") +
                        (named ? " after '" + tok[0] + "'" : ""));
        Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
        for (size_t k = 0; k < count; ++k) {
            double v = 0.0;
            if (!parse_number(tok[skip + k], v))
                throw Error(line_prefix(path, line) + "expected a finite number, found '" +
                            tok[skip + k] + "' (value " + std::to_string(k + 1) + " of " +
                            std::to_string(count) + ")");
            m(static_cast<int>(k / 4), static_cast<int>(k % 4)) = v;
        }
        if (const std::string problem = rigid_problem(m); !problem.empty())
            throw Error(line_prefix(path, line) + problem + " (expected a rigid transform)");
        PoseLine p;
        p.line = line;
        p.pose.matrix() = m;
        if (named) {
            p.name = tok[0];
            const auto [it, fresh] = seen.emplace(p.name, line);
            if (!fresh)
                throw Error(line_prefix(path, line) + "'" + p.name + "' already has a pose (line " +
                            std::to_string(it->second) + ")");
        }
        out.push_back(std::move(p));
    }
    if (out.empty())
        throw Error(path +
                    ": no pose found (expected one line of 12 or 16 numbers per cloud, "
                    "optionally led by the file name)");
    return out;
}

std::shared_ptr<const std::vector<PoseLine>> read_poses_file_cached(const std::string& path) {
    // Keyed by path, size and modification time: an edited file is read again.
    using Key = std::tuple<std::string, uintmax_t, int64_t>;
    static Memo<Key, std::vector<PoseLine>> cache(16);
    std::error_code ec;
    const uintmax_t size = fs::file_size(path, ec);
    const fs::file_time_type mtime = ec ? fs::file_time_type{} : fs::last_write_time(path, ec);
    if (ec) return std::make_shared<const std::vector<PoseLine>>(read_poses_file(path));
    const Key key{path, size, static_cast<int64_t>(mtime.time_since_epoch().count())};
    return cache.get(key, [&] { return read_poses_file(path); });
}

std::vector<Pose> poses_for_files(const std::vector<PoseLine>& lines, const std::string& path,
                                  const std::vector<std::string>& files, const std::string& dir) {
    std::vector<Pose> out;
    out.reserve(files.size());
    if (lines.empty() || lines.front().name.empty()) {
        if (lines.size() > files.size())
            throw Error(line_prefix(path, lines[files.size()].line) + "pose " +
                        std::to_string(files.size() + 1) + ", but " + dir + " has only " +
                        std::to_string(files.size()) +
                        " matching cloud files (expected one pose per file, in sorted file order)");
        if (lines.size() < files.size())
            throw Error(line_prefix(path, lines.back().line) + "the file ends after " +
                        std::to_string(lines.size()) + " poses, but " + dir + " has " +
                        std::to_string(files.size()) + " matching cloud files (first without a " +
                        "pose: " + files[lines.size()] + "; expected one pose per file, in " +
                        "sorted file order)");
        for (const auto& l : lines) out.push_back(l.pose);
        return out;
    }
    std::map<std::string, size_t> index;  // full name and stem -> file index
    for (size_t i = 0; i < files.size(); ++i) {
        index.emplace(files[i], i);
        index.emplace(fs::path(files[i]).stem().string(), i);
    }
    std::vector<const PoseLine*> by_file(files.size(), nullptr);
    for (const auto& l : lines) {
        const auto it = index.find(l.name);
        if (it == index.end())
            throw Error(line_prefix(path, l.line) + "'" + l.name +
                        "' is not a matching cloud file in " + dir +
                        " (expected a file name, with or without its extension)");
        if (by_file[it->second])
            throw Error(line_prefix(path, l.line) + "'" + l.name + "' names " + files[it->second] +
                        ", which already has a pose (line " +
                        std::to_string(by_file[it->second]->line) + ")");
        by_file[it->second] = &l;
    }
    for (size_t i = 0; i < files.size(); ++i) {
        if (!by_file[i])
            throw Error(path + ": no pose for " + files[i] + " of " + dir +
                        " (expected a line starting with its name)");
        out.push_back(by_file[i]->pose);
    }
    return out;
}

Pose read_kitti_calib_tr(const std::string& path) {
    std::istringstream in(read_file(path));
    size_t line = 0;
    for (std::string raw; std::getline(in, raw);) {
        ++line;
        auto tok = line_tokens(raw);
        if (tok.empty() || (tok[0] != "Tr:" && tok[0] != "Tr")) continue;
        size_t skip = 1;
        if (tok[0] == "Tr" && tok.size() > 1 && tok[1] == ":") skip = 2;
        if (tok.size() - skip != 12)
            throw Error(line_prefix(path, line) +
                        "expected 'Tr:' and 12 numbers (T_cam0_velo, 3x4 row by row), found " +
                        std::to_string(tok.size() - skip));
        Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
        for (size_t k = 0; k < 12; ++k) {
            double v = 0.0;
            if (!parse_number(tok[skip + k], v))
                throw Error(line_prefix(path, line) + "expected a finite number, found '" +
                            tok[skip + k] + "'");
            m(static_cast<int>(k / 4), static_cast<int>(k % 4)) = v;
        }
        if (const std::string problem = rigid_problem(m); !problem.empty())
            throw Error(line_prefix(path, line) + "Tr: " + problem +
                        " (expected the rigid transform T_cam0_velo)");
        Pose tr;
        tr.matrix() = m;
        return tr;
    }
    throw Error(path + ": no 'Tr:' line (expected the velodyne-to-camera-0 transform, 12 numbers)");
}

uint64_t loader_item_seed(const std::string& loader, uint64_t sample_seed,
                          const std::string& item) {
    return derive_seed(derive_seed(sample_seed, loader), item);
}

}  // namespace pcb
