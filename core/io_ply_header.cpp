// PLY header parser: magic, format, comment/obj_info, element, property and list property lines.
#include <utility>

#include "core/io_detail.hpp"
#include "core/io_ply_detail.hpp"

namespace pcb::io_detail {
namespace {

constexpr std::pair<const char*, PlyType> kTypeNames[] = {
    {"char", PlyType::i8},    {"uchar", PlyType::u8},   {"short", PlyType::i16},
    {"ushort", PlyType::u16}, {"int", PlyType::i32},    {"uint", PlyType::u32},
    {"float", PlyType::f32},  {"double", PlyType::f64}, {"int8", PlyType::i8},
    {"uint8", PlyType::u8},   {"int16", PlyType::i16},  {"uint16", PlyType::u16},
    {"int32", PlyType::i32},  {"uint32", PlyType::u32}, {"float32", PlyType::f32},
    {"float64", PlyType::f64}};

bool type_from_name(std::string_view name, PlyType& type) {
    for (const auto& [n, t] : kTypeNames)
        if (name == n) return type = t, true;
    return false;
}

PlyType header_type(const std::string& path, size_t line, std::string_view name) {
    PlyType t;
    if (!type_from_name(name, t))
        throw line_error(path, line, "unknown PLY property type '" + std::string(name) + "'");
    return t;
}

void header_property(const std::string& path, size_t line, const std::vector<std::string_view>& tok,
                     PlyHeader& h) {
    if (h.elements.empty()) throw line_error(path, line, "'property' before any 'element'");
    PlyProperty p;
    const bool list = tok.size() >= 2 && tok[1] == "list";
    if (tok.size() != (list ? 5u : 3u)) throw line_error(path, line, "malformed 'property' line");
    if (list) {
        p.is_list = true;
        p.count_type = header_type(path, line, tok[2]);
        if (is_float(p.count_type)) throw line_error(path, line, "list count must be an integer");
    }
    p.type = header_type(path, line, tok[list ? 3 : 1]);
    p.name = std::string(tok.back());
    h.elements.back().props.push_back(std::move(p));
}

void header_line(const std::string& path, size_t line, const std::vector<std::string_view>& tok,
                 PlyHeader& h, bool& have_format) {
    const std::string_view key = tok[0];
    if (key == "comment" || key == "obj_info") return;
    if (key == "property") return header_property(path, line, tok, h);
    if (key == "element") {
        if (tok.size() != 3) throw line_error(path, line, "malformed 'element' line");
        const long long n = number<long long>(tok[2], path, line);
        if (n < 0) throw line_error(path, line, "negative element count");
        h.elements.push_back({std::string(tok[1]), static_cast<size_t>(n), {}});
    } else if (key == "format") {
        if (tok.size() != 3 || tok[2] != "1.0")
            throw line_error(path, line, "expected 'format <encoding> 1.0'");
        if (tok[1] == "ascii")
            h.format = PlyFormat::ascii;
        else if (tok[1] == "binary_little_endian")
            h.format = PlyFormat::binary_little_endian;
        else if (tok[1] == "binary_big_endian")
            h.format = PlyFormat::binary_big_endian;
        else
            throw line_error(path, line, "unknown PLY format '" + std::string(tok[1]) + "'");
        have_format = true;
    } else {
        throw line_error(path, line, "unknown PLY header keyword '" + std::string(key) + "'");
    }
}

}  // namespace

PlyHeader parse_ply_header(const std::string& path, std::string_view data) {
    LineReader lines(data);
    std::string_view line;
    std::vector<std::string_view> tok;
    if (!lines.next(line) || (split(line, tok), tok.size() != 1 || tok[0] != "ply"))
        throw Error(path + ": not a PLY file (no 'ply' magic line)");
    PlyHeader h;
    bool have_format = false;
    for (;;) {
        if (!lines.next(line)) throw Error(path + ": PLY header has no 'end_header'");
        split(line, tok);
        if (tok.empty()) continue;
        if (tok[0] == "end_header") break;
        header_line(path, lines.line(), tok, h, have_format);
    }
    if (!have_format) throw Error(path + ": PLY header has no 'format' line");
    h.data_offset = lines.offset();
    h.data_line = lines.line() + 1;
    return h;
}

}  // namespace pcb::io_detail
