#include "harness/outputs.hpp"

#include <cstring>
#include <filesystem>

#include "core/error.hpp"
#include "core/fs.hpp"
#include "core/hash.hpp"

namespace pcb {

namespace fs = std::filesystem;

namespace {

constexpr char kMagic[] = "PCBOUT1\n";
constexpr size_t kMagicSize = 8;
constexpr uint8_t kCloud = 1, kKeypoints = 2;
constexpr char kStageMagic[] = "PCBSTG1\n";

template <class T>
void put(std::string& out, const T& v) {
    out.append(reinterpret_cast<const char*>(&v), sizeof(T));
}
template <class T>
void put_array(std::string& out, const std::vector<T>& v) {
    out.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
}

// Reads the bytes of one file in order; every read is bounds-checked.
class Reader {
public:
    Reader(const std::string& bytes, std::string where) : b_(bytes), where_(std::move(where)) {}
    template <class T>
    T get() {
        T v;
        take(&v, sizeof(T));
        return v;
    }
    template <class T>
    void get_array(std::vector<T>& v, uint64_t n) {
        if (n > (b_.size() - at_) / sizeof(T)) fail("ends early");
        v.resize(n);
        take(v.data(), n * sizeof(T));
    }
    void header(uint8_t kind) {
        if (b_.size() < kMagicSize || b_.compare(0, kMagicSize, kMagic) != 0)
            fail("not a pcbench output file");
        at_ = kMagicSize;
        if (get<uint8_t>() != kind) fail("holds another kind of output");
    }
    void skip(size_t n) { at_ += n; }
    // A length-prefixed (uint64) chunk.
    std::string chunk() {
        const auto n = get<uint64_t>();
        if (n > b_.size() - at_) fail("ends early");
        at_ += n;
        return b_.substr(at_ - n, n);
    }
    void end() const {
        if (at_ != b_.size()) fail("has trailing bytes");
    }
    [[noreturn]] void fail(const std::string& what) const {
        throw Error(where_ + ": " + what + " (byte " + std::to_string(at_) + ")");
    }

private:
    void take(void* dst, size_t n) {
        if (n > b_.size() - at_) fail("ends early");
        std::memcpy(dst, b_.data() + at_, n);
        at_ += n;
    }
    const std::string& b_;
    std::string where_;
    size_t at_ = 0;
};

std::string write_blob(const std::string& out_dir, const std::string& bytes) {
    const std::string sha = sha256_hex(bytes);
    const fs::path path = fs::path(outputs_dir(out_dir)) / (sha + ".bin");
    std::error_code ec;
    if (!fs::exists(path, ec)) atomic_write_string(path.string(), bytes);
    return sha;
}

std::string read_blob(const std::string& out_dir, const std::string& sha) {
    const std::string path = (fs::path(outputs_dir(out_dir)) / (sha + ".bin")).string();
    std::string bytes = read_file(path);
    if (sha256_hex(bytes) != sha)
        throw Error(path + ": damaged (its content no longer hashes to its name)");
    return bytes;
}

}  // namespace

std::string outputs_dir(const std::string& out_dir) {
    return (fs::path(out_dir) / "outputs").string();
}

std::string encode_cloud(const Cloud& c) {
    c.check("kept output");
    std::string out(kMagic, kMagicSize);
    put(out, kCloud);
    put(out, static_cast<uint8_t>((c.has_normals() ? 1 : 0) | (c.has_colors() ? 2 : 0) |
                                  (c.has_intensity() ? 4 : 0)));
    put(out, static_cast<uint64_t>(c.size()));
    put_array(out, c.points);
    put_array(out, c.normals);
    put_array(out, c.colors);
    put_array(out, c.intensity);
    return out;
}

Cloud decode_cloud(const std::string& bytes, const std::string& where) {
    Reader r(bytes, where);
    r.header(kCloud);
    const auto flags = r.get<uint8_t>();
    const auto n = r.get<uint64_t>();
    if (flags & ~7u) r.fail("unknown field flags");
    Cloud c;
    r.get_array(c.points, n);
    if (flags & 1) r.get_array(c.normals, n);
    if (flags & 2) r.get_array(c.colors, n);
    if (flags & 4) r.get_array(c.intensity, n);
    r.end();
    return c;
}

std::string encode_keypoints(const Keypoints& k) {
    std::string out(kMagic, kMagicSize);
    put(out, kKeypoints);
    put(out, static_cast<uint8_t>((k.source_index.empty() ? 0 : 1) | (k.response.empty() ? 0 : 2)));
    put(out, static_cast<uint64_t>(k.size()));
    put_array(out, k.points);
    put_array(out, k.source_index);
    put_array(out, k.response);
    return out;
}

Keypoints decode_keypoints(const std::string& bytes, const std::string& where) {
    Reader r(bytes, where);
    r.header(kKeypoints);
    const auto flags = r.get<uint8_t>();
    const auto n = r.get<uint64_t>();
    if (flags & ~3u) r.fail("unknown field flags");
    Keypoints k;
    r.get_array(k.points, n);
    if (flags & 1) r.get_array(k.source_index, n);
    if (flags & 2) r.get_array(k.response, n);
    r.end();
    return k;
}

std::string encode_stage_output(const StageOutput& o) {
    std::string out(kStageMagic, kMagicSize);
    auto chunk = [&](const std::string& bytes) {
        put(out, static_cast<uint64_t>(bytes.size()));
        out += bytes;
    };
    json head = {
        {"seconds", o.seconds}, {"counts", o.counts}, {"keypoints", o.keypoints.has_value()}};
    if (o.features)
        head["features"] = {{"descriptor", o.features->descriptor}, {"dim", o.features->dim}};
    chunk(head.dump());
    chunk(encode_cloud(o.cloud));
    if (o.keypoints) chunk(encode_keypoints(*o.keypoints));
    if (o.features) {
        std::string rows;
        put(rows, static_cast<uint64_t>(o.features->data.size()));
        put_array(rows, o.features->data);
        chunk(rows);
    }
    return out;
}

StageOutput decode_stage_output(const std::string& bytes, const std::string& where) {
    if (bytes.compare(0, kMagicSize, kStageMagic) != 0)
        throw Error(where + ": not a stage-cache file");
    Reader r(bytes, where);
    r.skip(kMagicSize);
    StageOutput o;
    try {
        const json head = json::parse(r.chunk());
        o.seconds = head.at("seconds").get<double>();
        o.counts = head.at("counts").get<std::vector<std::pair<std::string, double>>>();
        o.cloud = decode_cloud(r.chunk(), where);
        if (head.at("keypoints").get<bool>()) o.keypoints = decode_keypoints(r.chunk(), where);
        if (head.contains("features")) {
            Features f;
            f.descriptor = head["features"].at("descriptor").get<std::string>();
            f.dim = head["features"].at("dim").get<int>();
            const std::string rows = r.chunk();
            Reader fr(rows, where);
            fr.get_array(f.data, fr.get<uint64_t>());
            fr.end();
            if (f.dim <= 0 || f.data.size() % static_cast<size_t>(f.dim) != 0 ||
                f.size() != (o.keypoints ? o.keypoints->size() : 0))
                throw Error(where + ": the features do not match the keypoints");
            o.features = std::move(f);
        }
    } catch (const json::exception& e) {
        throw Error(where + ": " + e.what());
    }
    r.end();
    return o;
}

ojson store_outputs(const std::string& out_dir, const ChainOutputs& out) {
    ojson o = ojson::object();
    o["pred"] = write_blob(out_dir, encode_cloud(out.pred));
    if (out.cloud_b) o["cloud_b"] = write_blob(out_dir, encode_cloud(*out.cloud_b));
    if (out.kp_a) o["keypoints_a"] = write_blob(out_dir, encode_keypoints(*out.kp_a));
    if (out.kp_b) o["keypoints_b"] = write_blob(out_dir, encode_keypoints(*out.kp_b));
    if (out.alignment) {
        const Alignment& a = *out.alignment;
        ojson m = ojson::array();
        for (int i = 0; i < 4; ++i)
            for (int j = 0; j < 4; ++j) m.push_back(a.T_target_source.matrix()(i, j));
        o["alignment"] = {{"T_target_source", m},
                          {"ransac_iterations", a.ransac_iterations},
                          {"inliers", a.inliers},
                          {"correspondences", a.correspondences},
                          {"converged", a.converged}};
    }
    o["stage_time_s"] = out.stage_time_s;
    return o;
}

std::optional<ChainOutputs> load_outputs(const std::string& out_dir, const RunRecord& record,
                                         std::string& why) {
    if (!record.outputs.is_object()) {
        why = "the record keeps no outputs (run with --keep-outputs to keep them)";
        return std::nullopt;
    }
    const ojson& o = record.outputs;
    try {
        ChainOutputs out;
        auto sha = [&](const char* key) { return o.at(key).get<std::string>(); };
        out.pred = decode_cloud(read_blob(out_dir, sha("pred")), sha("pred"));
        if (o.contains("cloud_b"))
            out.cloud_b = decode_cloud(read_blob(out_dir, sha("cloud_b")), sha("cloud_b"));
        if (o.contains("keypoints_a"))
            out.kp_a = decode_keypoints(read_blob(out_dir, sha("keypoints_a")), sha("keypoints_a"));
        if (o.contains("keypoints_b"))
            out.kp_b = decode_keypoints(read_blob(out_dir, sha("keypoints_b")), sha("keypoints_b"));
        if (o.contains("alignment")) {
            const ojson& a = o["alignment"];
            Alignment al;
            const ojson& m = a.at("T_target_source");
            if (!m.is_array() || m.size() != 16) throw Error("alignment: expected 16 values");
            for (int i = 0; i < 4; ++i)
                for (int j = 0; j < 4; ++j) al.T_target_source.matrix()(i, j) = m[i * 4 + j];
            al.ransac_iterations = a.at("ransac_iterations").get<int64_t>();
            al.inliers = a.at("inliers").get<int64_t>();
            al.correspondences = a.at("correspondences").get<int64_t>();
            al.converged = a.at("converged").get<bool>();
            out.alignment = al;
        }
        for (const auto& [k, v] : o.at("stage_time_s").items()) out.stage_time_s[k] = v;
        return out;
    } catch (const std::exception& e) {
        why = std::string("its kept outputs cannot be read: ") + e.what();
        return std::nullopt;
    }
}

}  // namespace pcb
