// Extension dispatch plus the helpers every format shares (core/io_detail.hpp): file loading,
// error-message format, the non-finite / empty-cloud policy and text tokenising.
#include "core/io.hpp"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <memory>

#include "core/fs.hpp"
#include "core/io_detail.hpp"

namespace pcb {

NonFinitePolicy non_finite_policy(const std::string& name) {
    if (name == "reject") return NonFinitePolicy::reject;
    if (name == "drop") return NonFinitePolicy::drop;
    throw Error("non-finite policy: expected reject or drop, got '" + name + "'");
}

namespace io_detail {

std::string slurp(const std::string& path) {
    namespace fs = std::filesystem;
    std::error_code ec;
    // fopen succeeds on a directory and ftell then reports nonsense, so rule it out first.
    if (fs::is_directory(path, ec)) throw Error(path + ": is a directory, not a file");
    std::unique_ptr<std::FILE, int (*)(std::FILE*)> file(std::fopen(path.c_str(), "rb"),
                                                         &std::fclose);
    if (!file) throw Error(path + ": cannot open for reading: " + std::strerror(errno));
    std::string data;
    const auto size = fs::file_size(path, ec);
    if (!ec) data.resize(static_cast<size_t>(size));
    data.resize(std::fread(data.data(), 1, data.size(), file.get()));
    // The size is only a hint (the file may be growing, or a pipe): read whatever is left.
    char block[1 << 16];
    for (size_t n; (n = std::fread(block, 1, sizeof block, file.get())) > 0;) data.append(block, n);
    if (std::ferror(file.get())) throw Error(path + ": read failed: " + std::strerror(errno));
    return data;
}

Error line_error(const std::string& path, size_t line, const std::string& what) {
    return Error(path + ": line " + std::to_string(line) + ": " + what);
}

Error byte_error(const std::string& path, size_t offset, const std::string& what) {
    return Error(path + ": byte " + std::to_string(offset) + ": " + what);
}

void PointPolicy::on_non_finite(const std::string& where) {
    if (options_.non_finite == NonFinitePolicy::reject)
        throw Error(path_ + ": " + where +
                    ": non-finite coordinate (NaN or Inf); to skip such points (the invalid "
                    "pixels of a depth camera) use the drop policy: --non-finite drop on the "
                    "command line, \"non_finite\": \"drop\" in a loader's params");
    ++dropped_;
}

void PointPolicy::finish(const Cloud& cloud) const {
    cloud.check(path_);
    if (options_.report) {
        options_.report->points_read = read_;
        options_.report->dropped_nonfinite = dropped_;
    }
    if (cloud.empty() && !options_.allow_empty) {
        std::string why = read_ == 0 ? "the file holds no points"
                                     : "all " + std::to_string(read_) + " points are non-finite";
        throw Error(path_ + ": empty cloud: " + why);
    }
}

const ReadOptions& mesh_read_options() {
    static const ReadOptions options;  // reject, no empty meshes
    return options;
}

void finish_mesh(const std::string& path, const Mesh& mesh) {
    if (mesh.vertices.empty()) throw Error(path + ": mesh has no vertices");
    if (mesh.triangles.empty()) throw Error(path + ": mesh has no faces");
    mesh.check(path);
}

bool LineReader::next(std::string_view& line) {
    if (pos_ >= text_.size()) return false;
    const size_t end = std::min(text_.find('\n', pos_), text_.size());
    line = text_.substr(pos_, end - pos_);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    pos_ = std::min(end + 1, text_.size());  // never past the end: binary PLY data starts here
    ++line_;
    return true;
}

std::string_view strip_comment(std::string_view line) {
    const size_t hash = line.find('#');
    return hash == std::string_view::npos ? line : line.substr(0, hash);
}

void split(std::string_view line, std::vector<std::string_view>& out, bool commas) {
    out.clear();
    auto is_sep = [commas](char c) {
        return c == ' ' || c == '\t' || c == '\v' || c == '\f' || c == '\r' || (commas && c == ',');
    };
    size_t i = 0;
    while (i < line.size()) {
        while (i < line.size() && is_sep(line[i])) ++i;
        const size_t start = i;
        while (i < line.size() && !is_sep(line[i])) ++i;
        if (i > start) out.push_back(line.substr(start, i - start));
    }
}

namespace {

// from_chars rejects a leading '+', which some writers emit.
std::string_view skip_plus(std::string_view t) {
    return t.size() > 1 && t[0] == '+' && t[1] != '-' ? t.substr(1) : t;
}

template <class F>
bool parse_floating(std::string_view token, F& value) {
    token = skip_plus(token);
    const char* end = token.data() + token.size();
    const auto [ptr, ec] = std::from_chars(token.data(), end, value);
    if (ptr != end || token.empty()) return false;
    if (ec == std::errc::result_out_of_range) {
        // from_chars leaves the value unset on overflow/underflow; strtod gives +-HUGE_VAL or the
        // denormal/zero, which is what the non-finite policy and the data expect.
        const std::string copy(token);
        value = static_cast<F>(std::strtod(copy.c_str(), nullptr));
        return true;
    }
    return ec == std::errc();
}

}  // namespace

bool parse_token(std::string_view token, double& value) { return parse_floating(token, value); }
bool parse_token(std::string_view token, float& value) {
    double wide = 0.0;
    if (!parse_floating(token, wide)) return false;
    // Going through double keeps out-of-range values as +-inf (see to_float); parsing a float
    // written with 9 significant digits via double still yields exactly that float.
    value = to_float(wide);
    return true;
}
bool parse_token(std::string_view token, long long& value) {
    token = skip_plus(token);
    const char* end = token.data() + token.size();
    const auto [ptr, ec] = std::from_chars(token.data(), end, value);
    return ec == std::errc() && ptr == end && !token.empty();
}

namespace {
template <class T>
void append_chars(std::string& out, T v, int precision) {
    char buf[40];
    const auto res = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general, precision);
    out.append(buf, res.ptr);
}
}  // namespace

void append_number(std::string& out, float v) { append_chars(out, v, 9); }
void append_number(std::string& out, double v) { append_chars(out, v, 17); }
void append_number(std::string& out, long long v) {
    char buf[24];
    out.append(buf, std::to_chars(buf, buf + sizeof buf, v).ptr);
}

}  // namespace io_detail

namespace {

[[noreturn]] void unsupported(const std::string& path, const char* what, const char* supported) {
    std::string ext = lower_extension(path);
    if (ext.empty()) ext = "(none)";
    throw Error(path + ": unsupported " + what + " file extension '" + ext +
                "' (supported: " + supported + ")");
}

constexpr const char* kCloudExts = ".ply .xyz .txt .bin .pcd";
constexpr const char* kMeshExts = ".off .obj .ply";

}  // namespace

Cloud read_cloud(const std::string& path, const ReadOptions& options) {
    const std::string ext = lower_extension(path);
    if (ext == ".ply") return read_ply_cloud(path, options);
    if (ext == ".xyz" || ext == ".txt") return read_xyz(path, options);
    if (ext == ".bin") return read_kitti_bin(path, options);
    if (ext == ".pcd") return read_pcd(path, options);
    unsupported(path, "cloud", kCloudExts);
}

void write_cloud(const std::string& path, const Cloud& cloud, const WriteOptions& options) {
    const std::string ext = lower_extension(path);
    if (ext == ".ply") return write_ply_cloud(path, cloud, options);
    if (ext == ".xyz" || ext == ".txt") return write_xyz(path, cloud);
    if (ext == ".bin") return write_kitti_bin(path, cloud);
    if (ext == ".pcd") return write_pcd(path, cloud);
    unsupported(path, "cloud", kCloudExts);
}

Mesh read_mesh(const std::string& path) {
    const std::string ext = lower_extension(path);
    if (ext == ".off") return read_off(path);
    if (ext == ".obj") return read_obj(path);
    if (ext == ".ply") return read_ply_mesh(path);
    unsupported(path, "mesh", kMeshExts);
}

void write_mesh(const std::string& path, const Mesh& mesh, const WriteOptions& options) {
    const std::string ext = lower_extension(path);
    if (ext == ".off") return write_off(path, mesh);
    if (ext == ".obj") return write_obj(path, mesh);
    if (ext == ".ply") return write_ply_mesh(path, mesh, options);
    unsupported(path, "mesh", kMeshExts);
}

}  // namespace pcb
