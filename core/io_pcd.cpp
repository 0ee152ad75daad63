// PCD clouds through PCL's PCDReader (header, then body: what pcl::io::loadPCDFile does, split so
// the header can be vetted first): ascii, binary or compressed, organized or not; fields x y z,
// normal_x/y/z, rgb/rgba (packed) and intensity of any numeric type. The only file of the I/O
// module that includes PCL headers.
#include <pcl/PCLPointCloud2.h>
#include <pcl/io/pcd_io.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "core/fs.hpp"
#include "core/io.hpp"
#include "core/io_detail.hpp"

namespace pcb {
namespace {

using namespace io_detail;
using Field = pcl::PCLPointField;

size_t field_size(uint8_t datatype) {
    switch (datatype) {
        case Field::BOOL:
        case Field::INT8:
        case Field::UINT8:
            return 1;
        case Field::INT16:
        case Field::UINT16:
            return 2;
        case Field::INT32:
        case Field::UINT32:
        case Field::FLOAT32:
            return 4;
        case Field::INT64:
        case Field::UINT64:
        case Field::FLOAT64:
            return 8;
        default:
            return 0;
    }
}

template <class T>
double as(const uint8_t* p) {
    T v;
    std::memcpy(&v, p, sizeof v);
    return static_cast<double>(v);
}

double field_value(const uint8_t* p, uint8_t datatype) {
    switch (datatype) {
        case Field::BOOL:
        case Field::UINT8:
            return as<uint8_t>(p);
        case Field::INT8:
            return as<int8_t>(p);
        case Field::INT16:
            return as<int16_t>(p);
        case Field::UINT16:
            return as<uint16_t>(p);
        case Field::INT32:
            return as<int32_t>(p);
        case Field::UINT32:
            return as<uint32_t>(p);
        case Field::INT64:
            return as<int64_t>(p);
        case Field::UINT64:
            return as<uint64_t>(p);
        case Field::FLOAT32:
            return as<float>(p);
        default:
            return as<double>(p);
    }
}

// The numbers after the keyword of a header line (non-numbers skipped: PCL judges those).
std::vector<double> header_numbers(const std::vector<std::string_view>& tok) {
    std::vector<double> out;
    for (size_t i = 1; i < tok.size(); ++i)
        if (double v; parse_token(tok[i], v)) out.push_back(v);
    return out;
}

// The header as PCL 1.13 will read it (pcd_io.cpp readHeader), checked by us first: PCL sizes
// its buffer from the header alone (points x point size) and zero-fills it, so one corrupt count
// could exhaust memory before any error; and it trusts what it reads: a negative COUNT, a SIZE
// other than 1/2/4/8, or a binary_compressed block whose uncompressed size is below points x
// point size make it read past its buffer (found by fuzz/fuzz_pcd). So before PCL sees a file:
// FIELDS, SIZE, TYPE and COUNT agree and hold sane values, WIDTH x HEIGHT = POINTS, ascii data
// does not claim far more than the file can hold (>= 2 characters a value), binary data holds
// every point, compressed data decompresses to exactly points x point size and lies in the file.
void check_header_against_file(const std::string& path, uintmax_t file_size) {
    std::ifstream in(path, std::ios::binary);
    std::string line, data_kind;
    std::vector<std::string_view> tok;
    std::vector<double> sizes, counts;
    size_t fields = 0, types = 0, header_line = 0;
    double points = -1, width = -1, height = -1;
    auto fail = [&](const std::string& what) {
        throw Error(path + ": line " + std::to_string(header_line) + ": PCD header: " + what);
    };
    auto whole = [](double v, double lo) { return v >= lo && v <= 1e15 && v == std::floor(v); };
    while (std::getline(in, line) && header_line < 1000) {
        ++header_line;
        split(line, tok);
        if (tok.empty() || tok[0][0] == '#') continue;
        const std::vector<double> v = header_numbers(tok);
        const std::string_view key = tok[0];
        // PCL takes a line by its keyword's first letters ("COUNTz 1 1222..." is a COUNT line to
        // it, whose huge count it then allocates: found by fuzz/fuzz_pcd), so a word that merely
        // starts with a keyword is an error here rather than a line this check skips.
        for (const std::string_view kw : {"VERSION", "FIELDS", "SIZE", "TYPE", "COUNT", "WIDTH",
                                          "HEIGHT", "VIEWPOINT", "POINTS"})
            if (key.size() > kw.size() && key.substr(0, kw.size()) == kw)
                fail("'" + std::string(key) + "' is not a header keyword (expected '" +
                     std::string(kw) + "')");
        if (key.substr(0, 4) == "DATA") {
            // Exactly "DATA ascii|binary|binary_compressed": PCL's own reading of other DATA
            // lines ("DATA binary_compr 0" followed by more header lines) made it take sizes
            // from header text and allocate gigabytes (found by fuzz/fuzz_pcd).
            if (key != "DATA" || tok.size() != 2 ||
                (tok[1] != "ascii" && tok[1] != "binary" && tok[1] != "binary_compressed"))
                fail("expected 'DATA ascii', 'DATA binary' or 'DATA binary_compressed'");
            data_kind = std::string(tok[1]);
            break;
        }
        if (key == "FIELDS") fields = tok.size() - 1;
        if (key == "TYPE") types = tok.size() - 1;
        if (key == "SIZE") {
            sizes = v;
            for (double x : v)
                if (x != 1 && x != 2 && x != 4 && x != 8) fail("SIZE values must be 1, 2, 4 or 8");
        }
        if (key == "COUNT") {
            counts = v;
            for (double x : v)
                if (!whole(x, 1)) fail("COUNT values must be whole numbers >= 1");
        }
        if ((key == "WIDTH" || key == "HEIGHT" || key == "POINTS") &&
            (v.size() != 1 || !whole(v[0], 0)))
            fail(std::string(key) + " must be one whole number >= 0");
        if (key == "WIDTH") width = v[0];
        if (key == "HEIGHT") height = v[0];
        if (key == "POINTS") points = v[0];
    }
    if (data_kind.empty()) fail("no DATA line");
    if (fields == 0 || sizes.size() != fields || types != fields ||
        (!counts.empty() && counts.size() != fields))
        fail("FIELDS, SIZE, TYPE and COUNT must name the same number of fields");
    if (width < 0 || (points >= 0 && height >= 0 && points != width * height))
        fail("WIDTH x HEIGHT must equal POINTS");
    const double n = points >= 0 ? points : width * std::max(height, 1.0);
    double step = 0;
    for (size_t i = 0; i < sizes.size(); ++i) step += sizes[i] * (counts.empty() ? 1 : counts[i]);
    const double claimed = n * step;
    const double data_at = static_cast<double>(static_cast<uintmax_t>(in.tellg()));
    const double available = static_cast<double>(file_size) - data_at;
    char what[200];
    if (claimed > 256.0 * static_cast<double>(file_size) + (1 << 20)) {
        std::snprintf(what, sizeof what,
                      "claims %.0f bytes of points, more than a %ju-byte file "
                      "can hold",
                      claimed, file_size);
        fail(what);
    }
    if (data_kind == "binary" && available < claimed) {
        std::snprintf(what, sizeof what,
                      "binary data holds %.0f bytes, the header needs %.0f "
                      "(points x point size)",
                      available, claimed);
        fail(what);
    }
    if (data_kind != "binary_compressed") return;
    uint32_t lead[2] = {0, 0};  // compressed, uncompressed
    if (available < 8 || !in.read(reinterpret_cast<char*>(lead), 8))
        fail("binary_compressed data lacks its two leading sizes");
    if (static_cast<double>(lead[1]) != claimed) {
        std::snprintf(what, sizeof what,
                      "binary_compressed data decompresses to %u bytes, the "
                      "header needs %.0f (points x point size)",
                      lead[1], claimed);
        fail(what);
    }
    if (static_cast<double>(lead[0]) > available - 8) {
        std::snprintf(what, sizeof what,
                      "binary_compressed data claims %u compressed bytes, the "
                      "file holds %.0f after the header",
                      lead[0], available - 8);
        fail(what);
    }
}

pcl::PCLPointCloud2 load(const std::string& path) {
    // PCL reports a missing file only on stderr; check first so the error says what happened.
    std::error_code ec;
    if (!std::filesystem::exists(path, ec))
        throw Error(path + ": cannot open for reading: No such file or directory");
    if (!std::filesystem::is_regular_file(path, ec)) throw Error(path + ": not a regular file");
    check_header_against_file(path, std::filesystem::file_size(path, ec));
    pcl::PCDReader reader;
    pcl::PCLPointCloud2 cloud;
    try {
        // PCL 1.13 dereferences fields[0] when a header declares no fields (PCL issue #5854,
        // fixed in 1.14), so the header is checked on its own before the body is read.
        if (reader.readHeader(path, cloud) < 0 || cloud.fields.empty())
            throw Error(path + ": PCL could not read a PCD header (FIELDS, SIZE, TYPE, POINTS)");
        if (size_t{cloud.width} * cloud.height == 0) return cloud;  // nothing to read
        if (const int rc = reader.read(path, cloud); rc < 0)
            throw Error(path + ": PCL could not read the PCD data (status " + std::to_string(rc) +
                        ")");
    } catch (const Error&) {
        throw;
    } catch (const std::exception& e) {
        throw Error(path + ": PCL failed to read the PCD file: " + e.what());
    }
    return cloud;
}

// Validated field offsets, so the point loop can read without further checks.
const Field* find(const std::string& path, const pcl::PCLPointCloud2& c, const char* name) {
    for (const Field& f : c.fields) {
        if (f.name != name) continue;
        const size_t size = field_size(f.datatype);
        if (size == 0 || f.offset + size > c.point_step)
            throw Error(path + ": PCD field '" + f.name + "' has an unsupported type or layout");
        return &f;
    }
    return nullptr;
}

void check_layout(const std::string& path, const pcl::PCLPointCloud2& c) {
    if (c.is_bigendian) throw Error(path + ": big-endian PCD data is not supported");
    const size_t need = c.height == 0 || c.width == 0
                            ? 0
                            : size_t{c.height - 1} * c.row_step + size_t{c.width} * c.point_step;
    if (c.data.size() < need || c.row_step < size_t{c.width} * c.point_step)
        throw Error(path + ": PCD data is shorter than its WIDTH x HEIGHT points");
}

Rgb8 unpack_rgb(const uint8_t* p) {
    uint32_t packed;
    std::memcpy(&packed, p, 4);  // packed float or uint32: the same four bytes
    return {static_cast<uint8_t>(packed >> 16), static_cast<uint8_t>(packed >> 8),
            static_cast<uint8_t>(packed)};
}

struct PcdFields {
    const Field *x, *y, *z, *nx, *ny, *nz, *rgb, *intensity;
};

PcdFields find_fields(const std::string& path, const pcl::PCLPointCloud2& c) {
    PcdFields f{find(path, c, "x"),        find(path, c, "y"),        find(path, c, "z"),
                find(path, c, "normal_x"), find(path, c, "normal_y"), find(path, c, "normal_z"),
                find(path, c, "rgb"),      find(path, c, "intensity")};
    if (!f.x || !f.y || !f.z) throw Error(path + ": PCD file has no x, y, z fields");
    if (!f.nx || !f.ny || !f.nz) f.nx = f.ny = f.nz = nullptr;
    if (!f.rgb) f.rgb = find(path, c, "rgba");
    if (f.rgb && field_size(f.rgb->datatype) != 4)
        throw Error(path + ": PCD field '" + f.rgb->name + "' must be 4 bytes (packed colour)");
    return f;
}

void add_point(Cloud& cloud, const PcdFields& f, const uint8_t* p, const Vec3f& xyz) {
    auto value = [p](const Field* fd) {
        return to_float(field_value(p + fd->offset, fd->datatype));
    };
    cloud.points.push_back(xyz);
    if (f.nx) cloud.normals.emplace_back(value(f.nx), value(f.ny), value(f.nz));
    if (f.rgb) cloud.colors.push_back(unpack_rgb(p + f.rgb->offset));
    if (f.intensity) cloud.intensity.push_back(value(f.intensity));
}

void add_field(pcl::PCLPointCloud2& c, const char* name) {
    Field f;
    f.name = name;
    f.offset = c.point_step;
    f.datatype = Field::FLOAT32;  // PCL convention: packed rgb is a float field too
    f.count = 1;
    c.fields.push_back(f);
    c.point_step += 4;
}

pcl::PCLPointCloud2 to_pcl(const Cloud& cloud) {
    pcl::PCLPointCloud2 c;
    for (const char* n : {"x", "y", "z"}) add_field(c, n);
    if (cloud.has_normals())
        for (const char* n : {"normal_x", "normal_y", "normal_z"}) add_field(c, n);
    if (cloud.has_colors()) add_field(c, "rgb");
    if (cloud.has_intensity()) add_field(c, "intensity");
    c.width = static_cast<uint32_t>(cloud.size());
    c.height = 1;
    c.row_step = c.point_step * c.width;
    c.is_dense = true;
    c.data.resize(size_t{c.row_step});
    uint8_t* out = c.data.data();
    auto put = [&out](const void* v, size_t n) { std::memcpy(out, v, n), out += n; };
    for (size_t i = 0; i < cloud.size(); ++i) {
        put(cloud.points[i].data(), 12);
        if (cloud.has_normals()) put(cloud.normals[i].data(), 12);
        if (cloud.has_colors()) {
            const Rgb8 k = cloud.colors[i];
            const uint32_t packed = uint32_t{k.r} << 16 | uint32_t{k.g} << 8 | k.b;
            put(&packed, 4);
        }
        if (cloud.has_intensity()) put(&cloud.intensity[i], 4);
    }
    return c;
}

std::atomic<uint64_t> temp_counter{0};

}  // namespace

Cloud read_pcd(const std::string& path, const ReadOptions& options) {
    const pcl::PCLPointCloud2 c = load(path);
    check_layout(path, c);
    const PcdFields f = find_fields(path, c);
    PointPolicy policy(path, options);
    Cloud cloud;
    for (size_t row = 0; row < c.height; ++row) {
        for (size_t col = 0; col < c.width; ++col) {
            const uint8_t* p = c.data.data() + row * c.row_step + col * c.point_step;
            auto value = [p](const Field* fd) { return field_value(p + fd->offset, fd->datatype); };
            const Vec3f xyz(to_float(value(f.x)), to_float(value(f.y)), to_float(value(f.z)));
            const size_t index = row * c.width + col;
            if (policy.keep(xyz, [index] { return "point " + std::to_string(index); }))
                add_point(cloud, f, p, xyz);
        }
    }
    policy.finish(cloud);
    return cloud;
}

void write_pcd(const std::string& path, const Cloud& cloud) {
    cloud.check(path);
    if (cloud.size() > UINT32_MAX) throw Error(path + ": too many points for a PCD file");
    const pcl::PCLPointCloud2 c = to_pcl(cloud);
    const std::filesystem::path target(path);
    std::error_code ec;
    if (target.has_parent_path()) std::filesystem::create_directories(target.parent_path(), ec);
    // Same temporary naming as atomic_write, so cleanup tools recognise leftovers.
    const std::string tmp = path + ".tmp-" + std::to_string(::getpid()) + "-pcd" +
                            std::to_string(temp_counter.fetch_add(1));
    int rc = -1;
    try {
        rc = pcl::io::savePCDFile(tmp, c, Eigen::Vector4f::Zero(), Eigen::Quaternionf::Identity(),
                                  /*binary_mode=*/true);
    } catch (const std::exception& e) {
        std::filesystem::remove(tmp, ec);
        throw Error(path + ": PCL failed to write the PCD file: " + e.what());
    }
    if (rc < 0 || std::rename(tmp.c_str(), path.c_str()) != 0) {
        std::filesystem::remove(tmp, ec);
        throw Error(path + ": cannot write the PCD file (PCL status " + std::to_string(rc) + ")");
    }
}

}  // namespace pcb
