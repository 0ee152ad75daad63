// PLY writers: clouds (x y z [nx ny nz] [red green blue] [intensity]) and meshes (vertex + face
// with 'list uchar int vertex_indices'), in ascii or either binary byte order.
#include <algorithm>
#include <cstring>

#include "core/fs.hpp"
#include "core/io.hpp"
#include "core/io_detail.hpp"
#include "core/io_ply_detail.hpp"

namespace pcb {
namespace {

using namespace io_detail;

const char* format_name(PlyFormat f) {
    switch (f) {
        case PlyFormat::ascii:
            return "ascii";
        case PlyFormat::binary_little_endian:
            return "binary_little_endian";
        case PlyFormat::binary_big_endian:
            return "binary_big_endian";
    }
    return "ascii";
}

// Formats one record after another into large blocks, as text or in the file's byte order.
class RecordWriter {
public:
    RecordWriter(std::ostream& out, const WriteOptions& o)
        : block_(out),
          ascii_(o.ply_format == PlyFormat::ascii),
          double_(o.ply_double),
          swap_((o.ply_format == PlyFormat::binary_little_endian) != host_is_little_endian()) {}

    void real(float v) {
        if (ascii_) return text(v);
        if (double_) return put(static_cast<double>(v));
        put(v);
    }
    void f32(float v) { ascii_ ? text(v) : put(v); }
    void u8(uint8_t v) { ascii_ ? text(static_cast<long long>(v)) : put(v); }
    void i32(int32_t v) { ascii_ ? text(static_cast<long long>(v)) : put(v); }
    void end_record() {
        if (ascii_) block_.buf() += '\n';
        first_ = true;
        block_.maybe_flush();
    }
    void finish() { block_.flush(); }

private:
    template <class T>
    void text(T v) {
        if (!first_) block_.buf() += ' ';
        first_ = false;
        append_number(block_.buf(), v);
    }
    template <class T>
    void put(T v) {
        char b[sizeof(T)];
        std::memcpy(b, &v, sizeof v);
        if (swap_) std::reverse(b, b + sizeof b);
        block_.buf().append(b, sizeof b);
    }

    BlockWriter block_;
    bool ascii_, double_, swap_;
    bool first_ = true;
};

std::string header_start(const WriteOptions& o, size_t vertices) {
    return "ply\nformat " + std::string(format_name(o.ply_format)) +
           " 1.0\ncomment written by pcbench\nelement vertex " + std::to_string(vertices) + "\n";
}

void add_properties(std::string& h, const char* type, std::initializer_list<const char*> names) {
    for (const char* n : names) h += std::string("property ") + type + " " + n + "\n";
}

std::string cloud_header(const Cloud& c, const WriteOptions& o) {
    const char* real = o.ply_double ? "double" : "float";
    std::string h = header_start(o, c.size());
    add_properties(h, real, {"x", "y", "z"});
    if (c.has_normals()) add_properties(h, real, {"nx", "ny", "nz"});
    if (c.has_colors()) add_properties(h, "uchar", {"red", "green", "blue"});
    if (c.has_intensity()) add_properties(h, "float", {"intensity"});
    return h + "end_header\n";
}

void write_cloud_records(std::ostream& out, const Cloud& c, const WriteOptions& o) {
    RecordWriter w(out, o);
    for (size_t i = 0; i < c.size(); ++i) {
        for (int k = 0; k < 3; ++k) w.real(c.points[i][k]);
        if (c.has_normals())
            for (int k = 0; k < 3; ++k) w.real(c.normals[i][k]);
        if (c.has_colors()) {
            w.u8(c.colors[i].r);
            w.u8(c.colors[i].g);
            w.u8(c.colors[i].b);
        }
        if (c.has_intensity()) w.f32(c.intensity[i]);
        w.end_record();
    }
    w.finish();
}

void write_mesh_records(std::ostream& out, const Mesh& m, const WriteOptions& o) {
    RecordWriter w(out, o);
    for (const Vec3f& v : m.vertices) {
        for (int k = 0; k < 3; ++k) w.real(v[k]);
        w.end_record();
    }
    for (const auto& t : m.triangles) {
        w.u8(3);
        for (int32_t v : t) w.i32(v);
        w.end_record();
    }
    w.finish();
}

}  // namespace

void write_ply_cloud(const std::string& path, const Cloud& cloud, const WriteOptions& options) {
    cloud.check(path);
    const bool binary = options.ply_format != PlyFormat::ascii;
    atomic_write(
        path,
        [&](std::ostream& out) {
            out << cloud_header(cloud, options);
            write_cloud_records(out, cloud, options);
        },
        binary);
}

void write_ply_mesh(const std::string& path, const Mesh& mesh, const WriteOptions& options) {
    mesh.check(path);
    std::string h = header_start(options, mesh.vertices.size());
    add_properties(h, options.ply_double ? "double" : "float", {"x", "y", "z"});
    h += "element face " + std::to_string(mesh.triangles.size()) +
         "\nproperty list uchar int vertex_indices\nend_header\n";
    atomic_write(
        path,
        [&](std::ostream& out) {
            out << h;
            write_mesh_records(out, mesh, options);
        },
        options.ply_format != PlyFormat::ascii);
}

}  // namespace pcb
