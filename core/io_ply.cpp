// PLY reader (ascii, binary_little_endian, binary_big_endian 1.0). The file is read into memory
// and parsed from the buffer; one templated element loop serves both encodings so the vertex and
// face handling exists once (sources: core/io_ply_detail.hpp, header parsing:
// core/io_ply_header.cpp, writers: core/io_ply_write.cpp).
#include <algorithm>
#include <cstdint>
#include <cstring>

#include "core/io.hpp"
#include "core/io_detail.hpp"
#include "core/io_ply_detail.hpp"

namespace pcb {
namespace {

using namespace io_detail;

enum Slot { X, Y, Z, NX, NY, NZ, R, G, B, I, kSlots };

int vertex_slot(const std::string& name) {
    static const char* const kNames[][3] = {{"x", "", ""},
                                            {"y", "", ""},
                                            {"z", "", ""},
                                            {"nx", "normal_x", ""},
                                            {"ny", "normal_y", ""},
                                            {"nz", "normal_z", ""},
                                            {"red", "diffuse_red", "r"},
                                            {"green", "diffuse_green", "g"},
                                            {"blue", "diffuse_blue", "b"},
                                            {"intensity", "scalar_intensity", ""}};
    for (int s = 0; s < kSlots; ++s)
        for (const char* n : kNames[s])
            if (*n && name == n) return s;
    return -1;
}

uint8_t colour_value(double v, bool is_unit_float) {
    if (is_unit_float) v = std::round(v * 255.0);
    if (!(v > 0.0)) return 0;  // negative or NaN
    return v >= 255.0 ? 255 : static_cast<uint8_t>(v);
}

// Collects vertices into a Cloud (applying the policy) and faces into triangles.
struct PlySink {
    PlySink(const std::string& p, PointPolicy& pol, bool faces)
        : path(p), policy(pol), want_faces(faces) {}

    const std::string& path;
    PointPolicy& policy;
    bool want_faces;
    Cloud cloud;
    std::vector<std::array<int32_t, 3>> triangles;
    size_t vertex_count = 0;

    // Per-element plan: where each scalar property goes, and which list to keep.
    std::vector<int> slot;
    int keep_list = -1;
    bool has[kSlots] = {};
    bool colour_float[kSlots] = {};
    double vals[kSlots] = {};
    std::vector<double> list;

    enum Kind { skip, vertex, face } kind = skip;

    void plan(const PlyElement& el) {
        slot.assign(el.props.size(), -1);
        keep_list = -1;
        kind = el.name == "vertex" ? vertex : el.name == "face" && want_faces ? face : skip;
        std::fill(std::begin(has), std::end(has), false);
        for (size_t p = 0; p < el.props.size(); ++p) {
            const PlyProperty& prop = el.props[p];
            if (kind == face && prop.is_list &&
                (prop.name == "vertex_indices" || prop.name == "vertex_index"))
                keep_list = static_cast<int>(p);
            if (kind != vertex) continue;
            const int s = vertex_slot(prop.name);
            if (s < 0) continue;
            if (prop.is_list)
                throw Error(path + ": PLY vertex property '" + prop.name + "' is a list");
            slot[p] = s;
            has[s] = true;
            colour_float[s] = is_float(prop.type);
        }
        if (kind == vertex) start_vertices(el);
        if (kind == face && keep_list < 0)
            throw Error(path + ": PLY face element has no 'vertex_indices' list");
    }

    void start_vertices(const PlyElement& el) {
        if (!has[X] || !has[Y] || !has[Z])
            throw Error(path + ": PLY vertex element lacks x, y or z");
        has[NX] = has[NX] && has[NY] && has[NZ];
        has[R] = has[R] && has[G] && has[B];
        const size_t n = std::min<size_t>(el.count, 1 << 24);  // a lying header: grow instead
        cloud.points.reserve(n);
        if (has[NX]) cloud.normals.reserve(n);
        if (has[R]) cloud.colors.reserve(n);
        if (has[I]) cloud.intensity.reserve(n);
    }

    template <class Src>
    void add_vertex(const Src& src) {
        const Vec3f p(to_float(vals[X]), to_float(vals[Y]), to_float(vals[Z]));
        if (!policy.keep(p, [&] { return src.where(); })) return;
        cloud.points.push_back(p);
        if (has[NX])
            cloud.normals.emplace_back(to_float(vals[NX]), to_float(vals[NY]), to_float(vals[NZ]));
        if (has[R])
            cloud.colors.push_back({colour_value(vals[R], colour_float[R]),
                                    colour_value(vals[G], colour_float[G]),
                                    colour_value(vals[B], colour_float[B])});
        if (has[I]) cloud.intensity.push_back(to_float(vals[I]));
    }

    template <class Src>
    void add_face(const Src& src, size_t index) {
        const std::string what = "face " + std::to_string(index);
        if (list.size() < 3)
            throw Error(path + ": " + src.where() + ": " + what + " has fewer than 3 vertices");
        for (double v : list)
            if (!(v >= 0 && v < static_cast<double>(vertex_count)))
                throw Error(path + ": " + src.where() + ": " + what + " uses vertex index " +
                            std::to_string(static_cast<long long>(v)) + " but there are " +
                            std::to_string(vertex_count) + " vertices");
        for (size_t k = 1; k + 1 < list.size(); ++k)
            triangles.push_back({static_cast<int32_t>(list[0]), static_cast<int32_t>(list[k]),
                                 static_cast<int32_t>(list[k + 1])});
    }
};

template <class Src>
void read_record(Src& src, const PlyElement& el, size_t index, PlySink& sink) {
    src.begin(el, index);
    for (size_t p = 0; p < el.props.size(); ++p) {
        const PlyProperty& prop = el.props[p];
        if (!prop.is_list) {
            const double v = src.scalar(prop.type);
            if (sink.slot[p] >= 0) sink.vals[sink.slot[p]] = v;
            continue;
        }
        const double n = src.scalar(prop.count_type);
        if (n < 0) throw Error(sink.path + ": " + src.where() + ": negative list count");
        const bool keep = static_cast<int>(p) == sink.keep_list;
        if (keep) sink.list.clear();
        for (size_t k = 0; k < static_cast<size_t>(n); ++k) {
            const double v = src.scalar(prop.type);
            if (keep) sink.list.push_back(v);
        }
    }
    src.end();
    if (sink.kind == PlySink::vertex) sink.add_vertex(src);
    if (sink.kind == PlySink::face) sink.add_face(src, index);
}

// Fast path for binary elements without lists: one bounds check per record and only the kept
// properties decoded. Returns the records read; at a short record the generic loop takes over
// so the error names the exact offset.
size_t read_fixed(BinarySource& src, const PlyElement& el, PlySink& sink) {
    struct Kept {
        size_t offset;
        PlyType type;
        int slot;
    };
    std::vector<Kept> kept;
    size_t size = 0;
    for (size_t p = 0; p < el.props.size(); ++p) {
        if (el.props[p].is_list) return 0;
        if (sink.slot[p] >= 0) kept.push_back({size, el.props[p].type, sink.slot[p]});
        size += type_size(el.props[p].type);
    }
    // An element without properties has empty records: however many the header declares
    // (a count near 2^63 would otherwise loop for hours), there is nothing to read.
    if (size == 0) return el.count;
    size_t i = 0;
    for (const unsigned char* rec; i < el.count && (rec = src.record(size)); ++i) {
        for (const Kept& k : kept) sink.vals[k.slot] = src.decode_at(rec + k.offset, k.type);
        if (sink.kind == PlySink::vertex) sink.add_vertex(src);
    }
    return i;
}

size_t read_fixed(AsciiSource&, const PlyElement&, PlySink&) { return 0; }

template <class Src>
void read_body(Src& src, const PlyHeader& h, PlySink& sink) {
    for (const PlyElement& el : h.elements) {
        sink.plan(el);
        for (size_t i = read_fixed(src, el, sink); i < el.count; ++i) read_record(src, el, i, sink);
    }
    src.finish();
}

void read_ply(const std::string& path, PlySink& sink) {
    const std::string data = slurp(path);
    const PlyHeader h = parse_ply_header(path, data);
    const auto vertex = std::find_if(h.elements.begin(), h.elements.end(),
                                     [](const PlyElement& e) { return e.name == "vertex"; });
    if (vertex == h.elements.end()) throw Error(path + ": PLY file has no 'vertex' element");
    sink.vertex_count = vertex->count;  // known up front: faces may precede the vertices
    if (h.format == PlyFormat::ascii) {
        AsciiSource src(path, data, h);
        return read_body(src, h, sink);
    }
    const bool little = h.format == PlyFormat::binary_little_endian;
    BinarySource src(path, data, h.data_offset, little != host_is_little_endian());
    read_body(src, h, sink);
}

}  // namespace

Cloud read_ply_cloud(const std::string& path, const ReadOptions& options) {
    PointPolicy policy(path, options);
    PlySink sink(path, policy, /*faces=*/false);
    read_ply(path, sink);
    policy.finish(sink.cloud);
    return std::move(sink.cloud);
}

Mesh read_ply_mesh(const std::string& path) {
    PointPolicy policy(path, mesh_read_options());
    PlySink sink(path, policy, /*faces=*/true);
    read_ply(path, sink);
    Mesh mesh;
    mesh.vertices = std::move(sink.cloud.points);
    mesh.triangles = std::move(sink.triangles);
    finish_mesh(path, mesh);
    return mesh;
}

}  // namespace pcb
