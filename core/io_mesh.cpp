// OFF and OBJ triangle meshes. Polygons are fan-triangulated; every error names the line.
#include "core/fs.hpp"
#include "core/io.hpp"
#include "core/io_detail.hpp"

namespace pcb {
namespace {

using namespace io_detail;
using Triangle = std::array<int32_t, 3>;

// Next line with content (comments stripped); false at the end of the file.
bool next_tokens(LineReader& lines, std::vector<std::string_view>& tok) {
    std::string_view line;
    while (lines.next(line)) {
        split(strip_comment(line), tok);
        if (!tok.empty()) return true;
    }
    return false;
}

Vec3f vertex_at(const std::vector<std::string_view>& tok, size_t first, const std::string& path,
                size_t line) {
    if (tok.size() < first + 3) throw line_error(path, line, "vertex needs 3 coordinates");
    const Vec3f p(number<float>(tok[first], path, line), number<float>(tok[first + 1], path, line),
                  number<float>(tok[first + 2], path, line));
    if (!finite(p)) throw line_error(path, line, "non-finite vertex coordinate (NaN or Inf)");
    return p;
}

void fan(const std::vector<int32_t>& poly, std::vector<Triangle>& out) {
    for (size_t k = 1; k + 1 < poly.size(); ++k) out.push_back({poly[0], poly[k], poly[k + 1]});
}

// --- OFF ---

struct OffCounts {
    size_t vertices = 0, faces = 0;
};

// The header keyword: OFF, or COFF / NOFF / CNOFF (vertex lines then carry colours / normals
// after x y z, which are ignored). ModelNet40 glues the counts to it ("OFF490 518 0"): `glued`
// gets the digits.
bool off_keyword(std::string_view head, std::string_view& glued) {
    for (std::string_view kw : {"OFF", "COFF", "NOFF", "CNOFF"}) {
        if (head == kw) return true;
        if (head.size() > kw.size() && head.substr(0, kw.size()) == kw &&
            head.find_first_not_of("0123456789", kw.size()) == std::string_view::npos) {
            glued = head.substr(kw.size());
            return true;
        }
    }
    return false;
}

OffCounts off_counts(const std::string& path, LineReader& lines,
                     std::vector<std::string_view>& tok) {
    std::string_view glued;
    if (!next_tokens(lines, tok) || !off_keyword(tok[0], glued))
        throw Error(path +
                    ": not an OFF file (first line must be 'OFF', 'COFF', 'NOFF' or 'CNOFF')");
    if (!glued.empty()) {
        tok[0] = glued;  // "OFF490 518 0" -> "490 518 0"
    } else {
        tok.erase(tok.begin());  // counts may share the keyword's line
        if (tok.empty() && !next_tokens(lines, tok))
            throw line_error(path, lines.line() + 1, "unexpected end of file: expected 'nv nf ne'");
    }
    const size_t n = tok.size();
    if (n != 2 && n != 3) throw line_error(path, lines.line(), "expected counts 'nv nf ne'");
    const long long nv = number<long long>(tok[0], path, lines.line());
    const long long nf = number<long long>(tok[1], path, lines.line());
    if (nv < 0 || nf < 0 || nv > INT32_MAX)
        throw line_error(path, lines.line(), "invalid vertex or face count");
    return {static_cast<size_t>(nv), static_cast<size_t>(nf)};
}

void off_expect(const std::string& path, LineReader& lines, std::vector<std::string_view>& tok,
                const char* what, size_t index, size_t count) {
    if (!next_tokens(lines, tok))
        throw line_error(path, lines.line() + 1,
                         std::string("unexpected end of file: expected ") + what + " " +
                             std::to_string(index) + " of " + std::to_string(count));
}

void off_face(const std::string& path, size_t line, const std::vector<std::string_view>& tok,
              size_t nv, std::vector<int32_t>& poly) {
    const long long k = number<long long>(tok[0], path, line);
    if (k < 3) throw line_error(path, line, "face needs at least 3 vertices");
    if (tok.size() < static_cast<size_t>(k) + 1)
        throw line_error(path, line,
                         "face declares " + std::to_string(k) + " vertices but lists " +
                             std::to_string(tok.size() - 1));
    poly.clear();
    for (size_t j = 1; j <= static_cast<size_t>(k); ++j) {
        const long long v = number<long long>(tok[j], path, line);
        if (v < 0 || v >= static_cast<long long>(nv))
            throw line_error(path, line,
                             "vertex index " + std::to_string(v) + " out of range (" +
                                 std::to_string(nv) + " vertices)");
        poly.push_back(static_cast<int32_t>(v));
    }
}

// --- OBJ ---

// "a", "a/b", "a/b/c" or "a//c": the vertex index a (1-based, or negative = relative to the end).
int32_t obj_index(const std::string& path, size_t line, std::string_view token, size_t nv) {
    const long long v = number<long long>(token.substr(0, token.find('/')), path, line);
    const long long index = v > 0 ? v - 1 : static_cast<long long>(nv) + v;
    if (v == 0 || index < 0 || index > INT32_MAX)
        throw line_error(path, line, "invalid vertex index " + std::to_string(v));
    return static_cast<int32_t>(index);
}

// Positive indices may point at vertices defined further down, so they are checked at the end.
void obj_check(const std::string& path, const Mesh& mesh, const std::vector<size_t>& tri_line) {
    const auto nv = static_cast<int32_t>(mesh.vertices.size());
    for (size_t t = 0; t < mesh.triangles.size(); ++t)
        for (int32_t v : mesh.triangles[t])
            if (v >= nv)
                throw line_error(path, tri_line[t],
                                 "vertex index " + std::to_string(v + 1) + " out of range (" +
                                     std::to_string(nv) + " vertices)");
}

void write_vertex(std::string& buf, const char* prefix, const Vec3f& v) {
    buf += prefix;
    for (int k = 0; k < 3; ++k) {
        if (k) buf += ' ';
        append_number(buf, v[k]);
    }
    buf += '\n';
}

void write_face(std::string& buf, const char* prefix, const Triangle& t, int32_t base) {
    buf += prefix;
    for (int k = 0; k < 3; ++k) {
        buf += ' ';
        append_number(buf, static_cast<long long>(t[k]) + base);
    }
    buf += '\n';
}

}  // namespace

Mesh read_off(const std::string& path) {
    const std::string data = slurp(path);
    LineReader lines(data);
    std::vector<std::string_view> tok;
    const OffCounts counts = off_counts(path, lines, tok);
    Mesh mesh;
    // A vertex line has at least 5 characters ("0 0 0"), a face line 7 ("3 0 1 2"): a header
    // that declares more than the file can hold is refused before any allocation (a corrupt
    // count made the reader reserve 8 GB: found by fuzz/fuzz_off).
    if (counts.vertices > data.size() / 5 || counts.faces > data.size() / 7)
        throw line_error(path, 1,
                         "the header declares " + std::to_string(counts.vertices) +
                             " vertices and " + std::to_string(counts.faces) +
                             " faces, more than a " + std::to_string(data.size()) +
                             "-byte file can hold");
    mesh.vertices.reserve(counts.vertices);
    for (size_t i = 0; i < counts.vertices; ++i) {
        off_expect(path, lines, tok, "vertex", i, counts.vertices);
        mesh.vertices.push_back(vertex_at(tok, 0, path, lines.line()));
    }
    std::vector<int32_t> poly;
    for (size_t i = 0; i < counts.faces; ++i) {
        off_expect(path, lines, tok, "face", i, counts.faces);
        off_face(path, lines.line(), tok, counts.vertices, poly);
        fan(poly, mesh.triangles);
    }
    if (next_tokens(lines, tok))
        throw line_error(path, lines.line(), "extra data after the declared vertices and faces");
    finish_mesh(path, mesh);
    return mesh;
}

Mesh read_obj(const std::string& path) {
    const std::string data = slurp(path);
    LineReader lines(data);
    std::vector<std::string_view> tok;
    std::vector<int32_t> poly;
    std::vector<size_t> tri_line;
    Mesh mesh;
    while (next_tokens(lines, tok)) {
        const size_t line = lines.line();
        if (tok[0] == "v") {
            mesh.vertices.push_back(vertex_at(tok, 1, path, line));  // extra w / colour ignored
        } else if (tok[0] == "f") {
            if (tok.size() < 4) throw line_error(path, line, "face needs at least 3 vertices");
            poly.clear();
            for (size_t j = 1; j < tok.size(); ++j)
                poly.push_back(obj_index(path, line, tok[j], mesh.vertices.size()));
            fan(poly, mesh.triangles);
            tri_line.resize(mesh.triangles.size(), line);
        }
        // Everything else (vn vt vp o g s usemtl mtllib l ...) carries nothing we keep.
    }
    obj_check(path, mesh, tri_line);
    finish_mesh(path, mesh);
    return mesh;
}

void write_off(const std::string& path, const Mesh& mesh) {
    mesh.check(path);
    atomic_write(path, [&](std::ostream& out) {
        BlockWriter w(out);
        w.buf() += "OFF\n" + std::to_string(mesh.vertices.size()) + " " +
                   std::to_string(mesh.triangles.size()) + " 0\n";
        for (const Vec3f& v : mesh.vertices) write_vertex(w.buf(), "", v), w.maybe_flush();
        for (const Triangle& t : mesh.triangles) write_face(w.buf(), "3", t, 0), w.maybe_flush();
        w.flush();
    });
}

void write_obj(const std::string& path, const Mesh& mesh) {
    mesh.check(path);
    atomic_write(path, [&](std::ostream& out) {
        BlockWriter w(out);
        w.buf() += "# written by pcbench\n";
        for (const Vec3f& v : mesh.vertices) write_vertex(w.buf(), "v ", v), w.maybe_flush();
        for (const Triangle& t : mesh.triangles) write_face(w.buf(), "f", t, 1), w.maybe_flush();
        w.flush();
    });
}

}  // namespace pcb
