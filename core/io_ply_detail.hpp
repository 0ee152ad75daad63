// PLY header model and record sources shared by the PLY reader (core/io_ply.cpp), its header
// parser (core/io_ply_header.cpp) and the writers (core/io_ply_write.cpp). Internal, not public
// API.
#pragma once

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <vector>

#include "core/io.hpp"
#include "core/io_detail.hpp"

namespace pcb::io_detail {

enum class PlyType : uint8_t { i8, u8, i16, u16, i32, u32, f32, f64 };

inline size_t type_size(PlyType t) {
    constexpr size_t kSize[] = {1, 1, 2, 2, 4, 4, 4, 8};
    return kSize[static_cast<int>(t)];
}
inline bool is_float(PlyType t) { return t == PlyType::f32 || t == PlyType::f64; }

struct PlyProperty {
    std::string name;
    PlyType type = PlyType::f32;
    bool is_list = false;
    PlyType count_type = PlyType::u8;
};

struct PlyElement {
    std::string name;
    size_t count = 0;
    std::vector<PlyProperty> props;
};

struct PlyHeader {
    PlyFormat format = PlyFormat::ascii;
    std::vector<PlyElement> elements;
    size_t data_offset = 0;  // first byte after the "end_header" line
    size_t data_line = 0;    // number of the first line after it (ascii data)
};

/// Parses the header at the start of `data`; errors name `path` and the header line.
PlyHeader parse_ply_header(const std::string& path, std::string_view data);

// The two record sources below share one interface (begin, scalar, end, finish, where) so the
// reader's element loop is a template written once. Inline: they sit in the innermost loop.

inline std::string record_name(const PlyElement& el, size_t index) {
    return el.name + " " + std::to_string(index) + " of " + std::to_string(el.count);
}

// Reads the values of binary records, every read bounds-checked so truncation names its offset.
class BinarySource {
public:
    BinarySource(const std::string& path, std::string_view data, size_t pos, bool swap)
        : path_(path), data_(data), pos_(pos), swap_(swap) {}

    void begin(const PlyElement& el, size_t index) {
        el_ = &el, index_ = index, record_pos_ = pos_;
    }
    double scalar(PlyType t) {
        const size_t n = type_size(t);
        if (data_.size() - pos_ < n)
            throw byte_error(path_, pos_, "file ends inside " + record_name(*el_, index_));
        pos_ += n;
        return decode_at(bytes() + pos_ - n, t);
    }
    // The next `size` bytes as one record, or null when the file ends first.
    const unsigned char* record(size_t size) {
        if (data_.size() - pos_ < size) return nullptr;
        record_pos_ = pos_;
        pos_ += size;
        return bytes() + record_pos_;
    }
    double decode_at(const unsigned char* p, PlyType t) const {
        switch (t) {  // fixed-size copies per case, so memcpy compiles to plain loads
            case PlyType::i8:
                return load<int8_t>(p);
            case PlyType::u8:
                return load<uint8_t>(p);
            case PlyType::i16:
                return load<int16_t>(p);
            case PlyType::u16:
                return load<uint16_t>(p);
            case PlyType::i32:
                return load<int32_t>(p);
            case PlyType::u32:
                return load<uint32_t>(p);
            case PlyType::f32:
                return load<float>(p);
            case PlyType::f64:
                return load<double>(p);
        }
        return 0.0;
    }
    void end() {}
    void finish() {}  // trailing bytes after the last element are tolerated (padding)
    std::string where() const { return "byte " + std::to_string(record_pos_); }

private:
    const unsigned char* bytes() const {
        return reinterpret_cast<const unsigned char*>(data_.data());
    }
    template <class T>
    double load(const unsigned char* p) const {
        unsigned char b[sizeof(T)];
        std::memcpy(b, p, sizeof b);
        if (swap_) std::reverse(b, b + sizeof b);
        T v;
        std::memcpy(&v, b, sizeof v);
        return static_cast<double>(v);
    }

    const std::string& path_;
    std::string_view data_;
    size_t pos_, record_pos_ = 0;
    bool swap_;
    const PlyElement* el_ = nullptr;
    size_t index_ = 0;
};

// Reads ascii records, one per (non-blank) line.
class AsciiSource {
public:
    AsciiSource(const std::string& path, std::string_view data, const PlyHeader& h)
        : path_(path), lines_(data, h.data_offset, h.data_line) {}

    void begin(const PlyElement& el, size_t index) {
        el_ = &el, index_ = index;
        std::string_view line;
        do {
            if (!lines_.next(line))
                throw line_error(path_, lines_.line() + 1,
                                 "unexpected end of file: expected " + record_name(el, index));
            split(line, tok_);
        } while (tok_.empty());
        next_ = 0;
    }
    double scalar(PlyType t) {
        if (next_ >= tok_.size())
            throw line_error(path_, lines_.line(),
                             "too few values for " + record_name(*el_, index_));
        const std::string_view tok = tok_[next_++];
        if (is_float(t)) return number<double>(tok, path_, lines_.line());
        return static_cast<double>(number<long long>(tok, path_, lines_.line()));
    }
    void end() {
        if (next_ < tok_.size())
            throw line_error(
                path_, lines_.line(),
                "extra value '" + std::string(tok_[next_]) + "' in " + record_name(*el_, index_));
    }
    void finish() {
        std::string_view line;
        while (lines_.next(line)) {
            split(line, tok_);
            if (!tok_.empty())
                throw line_error(path_, lines_.line(), "extra data after the last PLY element");
        }
    }
    std::string where() const { return "line " + std::to_string(lines_.line()); }

private:
    const std::string& path_;
    LineReader lines_;
    std::vector<std::string_view> tok_;
    size_t next_ = 0;
    const PlyElement* el_ = nullptr;
    size_t index_ = 0;
};

}  // namespace pcb::io_detail
