// XYZ text clouds: one point a line, "x y z" or "x y z nx ny nz", separated by whitespace or
// commas. '#' starts a comment; blank lines are skipped. The first data line fixes the column
// count for the whole file.
#include "core/fs.hpp"
#include "core/io.hpp"
#include "core/io_detail.hpp"

namespace pcb {
namespace {

using namespace io_detail;

size_t check_columns(const std::string& path, size_t line, size_t found, size_t expected) {
    if (expected == 0) {
        if (found != 3 && found != 6)
            throw line_error(
                path, line,
                "expected 3 (x y z) or 6 (x y z nx ny nz) columns, found " + std::to_string(found));
        return found;
    }
    if (found != expected)
        throw line_error(path, line,
                         "expected " + std::to_string(expected) + " columns like the first data " +
                             "line, found " + std::to_string(found));
    return expected;
}

Vec3f vec_at(const std::vector<std::string_view>& tok, size_t first, const std::string& path,
             size_t line) {
    return Vec3f(number<float>(tok[first], path, line), number<float>(tok[first + 1], path, line),
                 number<float>(tok[first + 2], path, line));
}

}  // namespace

Cloud read_xyz(const std::string& path, const ReadOptions& options) {
    const std::string data = slurp(path);
    PointPolicy policy(path, options);
    LineReader lines(data);
    std::vector<std::string_view> tok;
    std::string_view line;
    size_t columns = 0;
    Cloud cloud;
    while (lines.next(line)) {
        split(strip_comment(line), tok, /*commas=*/true);
        if (tok.empty()) continue;
        const size_t n = lines.line();
        columns = check_columns(path, n, tok.size(), columns);
        // Parse the whole line first so a bad token is reported even on a dropped point.
        const Vec3f p = vec_at(tok, 0, path, n);
        const Vec3f normal = columns == 6 ? vec_at(tok, 3, path, n) : Vec3f::Zero();
        if (!policy.keep(p, [n] { return "line " + std::to_string(n); })) continue;
        cloud.points.push_back(p);
        if (columns == 6) cloud.normals.push_back(normal);
    }
    policy.finish(cloud);
    return cloud;
}

void write_xyz(const std::string& path, const Cloud& cloud) {
    cloud.check(path);
    atomic_write(path, [&](std::ostream& out) {
        BlockWriter w(out);
        std::string& buf = w.buf();
        auto put3 = [&buf](const Vec3f& v) {
            for (int k = 0; k < 3; ++k) {
                if (k) buf += ' ';
                append_number(buf, v[k]);
            }
        };
        for (size_t i = 0; i < cloud.size(); ++i) {
            put3(cloud.points[i]);
            if (cloud.has_normals()) {
                buf += ' ';
                put3(cloud.normals[i]);
            }
            buf += '\n';
            w.maybe_flush();
        }
        w.flush();
    });
}

}  // namespace pcb
