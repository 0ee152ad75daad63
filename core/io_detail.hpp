// Internal helpers shared by the readers and writers in core/io_*.cpp; not part of the public API.
// They keep the error-message format ("<path>: line <N>: ..." / "<path>: byte <N>: ...") and the
// non-finite / empty-cloud policy in one place so every format behaves the same.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <ostream>
#include <string>
#include <string_view>
#include <vector>

#include "core/error.hpp"
#include "core/io.hpp"

namespace pcb::io_detail {

/// The whole file in memory (sized up front, one read). Throws pcb::Error naming the file.
std::string slurp(const std::string& path);

Error line_error(const std::string& path, size_t line, const std::string& what);
Error byte_error(const std::string& path, size_t offset, const std::string& what);

inline bool finite(const Vec3f& p) {
    return std::isfinite(p.x()) && std::isfinite(p.y()) && std::isfinite(p.z());
}

/// double -> float without the undefined behaviour of an out-of-range cast: values beyond the
/// float range become +-inf, so the non-finite policy sees them.
inline float to_float(double v) {
    constexpr double kMax = std::numeric_limits<float>::max();
    if (v > kMax) return std::numeric_limits<float>::infinity();
    if (v < -kMax) return -std::numeric_limits<float>::infinity();
    return static_cast<float>(v);  // NaN stays NaN
}

inline bool host_is_little_endian() {
    const uint16_t probe = 1;
    return *reinterpret_cast<const unsigned char*>(&probe) == 1;
}

/// Applies ReadOptions to the points of one cloud as a reader produces them, then checks the
/// result. `where` is a callable returning the position ("line 12", "byte 340", "point 7"); it is
/// only called for a non-finite point, so readers pay nothing for it on clean data.
class PointPolicy {
public:
    PointPolicy(const std::string& path, const ReadOptions& options)
        : path_(path), options_(options) {}

    template <class Where>
    bool keep(const Vec3f& p, const Where& where) {
        ++read_;
        if (finite(p)) return true;
        on_non_finite(where());
        return false;
    }
    /// Fills options.report, checks the optional fields and rejects an empty cloud unless
    /// allow_empty. Call once, after the last point.
    void finish(const Cloud& cloud) const;

private:
    void on_non_finite(const std::string& where);

    const std::string& path_;
    const ReadOptions& options_;
    size_t read_ = 0;
    size_t dropped_ = 0;
};

/// Options that make a mesh reader reject non-finite vertices (meshes have no drop policy).
const ReadOptions& mesh_read_options();
/// Rejects a mesh with no vertices or no triangles and runs Mesh::check.
void finish_mesh(const std::string& path, const Mesh& mesh);

/// Iterates the lines of a text buffer, numbered from `first_line`, with '\r' stripped.
class LineReader {
public:
    explicit LineReader(std::string_view text, size_t pos = 0, size_t first_line = 1)
        : text_(text), pos_(pos), line_(first_line - 1) {}
    bool next(std::string_view& line);
    size_t line() const { return line_; }   // number of the line last returned
    size_t offset() const { return pos_; }  // byte offset just past it

private:
    std::string_view text_;
    size_t pos_;
    size_t line_;
};

/// Drops everything from the first '#' on.
std::string_view strip_comment(std::string_view line);
/// Splits on spaces and tabs (and commas when `commas`), into `out` (cleared first).
void split(std::string_view line, std::vector<std::string_view>& out, bool commas = false);

/// Parse a whole token; false when it is not entirely a number of that kind.
bool parse_token(std::string_view token, double& value);
bool parse_token(std::string_view token, float& value);
bool parse_token(std::string_view token, long long& value);

/// Parses a whole token or throws "<path>: line <N>: expected a number, found '<token>'".
template <class T>
T number(std::string_view token, const std::string& path, size_t line) {
    T value{};
    if (!parse_token(token, value))
        throw line_error(path, line, "expected a number, found '" + std::string(token) + "'");
    return value;
}

/// Buffers output and hands it to the stream in large blocks (writers build text and binary
/// records far faster in a string than through per-value stream insertion).
class BlockWriter {
public:
    explicit BlockWriter(std::ostream& out) : out_(out) { buf_.reserve(kBlock + 4096); }
    std::string& buf() { return buf_; }
    void maybe_flush() {
        if (buf_.size() >= kBlock) flush();
    }
    void flush() {
        out_.write(buf_.data(), static_cast<std::streamsize>(buf_.size()));
        buf_.clear();
    }

private:
    static constexpr size_t kBlock = 1 << 20;
    std::ostream& out_;
    std::string buf_;
};

/// Text that reads back to the same value: "%.9g" for float, "%.17g" for double.
void append_number(std::string& out, float v);
void append_number(std::string& out, double v);
void append_number(std::string& out, long long v);

}  // namespace pcb::io_detail
