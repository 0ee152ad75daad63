#include "methods/learned/model_meta.hpp"

#include <algorithm>
#include <nlohmann/json.hpp>

#include "core/error.hpp"

namespace pcb::learned {

using json = nlohmann::json;

const char* to_string(ModelKind kind) {
    switch (kind) {
        case ModelKind::detector:
            return "detector";
        case ModelKind::descriptor:
            return "descriptor";
        case ModelKind::upsampler:
            return "upsampler";
    }
    return "?";
}

const std::vector<std::string>& known_features() {
    static const std::vector<std::string> names = {"nx", "ny", "nz", "curv"};
    return names;
}

namespace {

// Reads the fields of one JSON object, naming "<file>: pcbench.json/<path>" in its errors.
struct Fields {
    const json& j;
    std::string file, path;  // path: "" for the top level, "preprocess/" below it

    [[noreturn]] void fail(const std::string& field, const std::string& what) const {
        throw Error(file + ": pcbench.json/" + path + field + " " + what);
    }
    const json& need(const std::string& field) const {
        if (!j.contains(field)) fail(field, "is missing");
        return j.at(field);
    }
    std::string str(const std::string& field) const {
        const json& v = need(field);
        if (!v.is_string()) fail(field, "is " + v.dump() + ", expected a string");
        return v.get<std::string>();
    }
    std::string str_in(const std::string& field, const std::vector<std::string>& allowed) const {
        const std::string v = str(field);
        if (std::find(allowed.begin(), allowed.end(), v) == allowed.end()) {
            std::string list;
            for (const auto& a : allowed) list += (list.empty() ? "\"" : " or \"") + a + "\"";
            fail(field, "is \"" + v + "\", expected " + list);
        }
        return v;
    }
    int64_t positive_int(const std::string& field) const {
        const json& v = need(field);
        if (!v.is_number_integer() || v.get<int64_t>() <= 0)
            fail(field, "is " + v.dump() + ", expected an integer > 0");
        return v.get<int64_t>();
    }
    double real_in(const std::string& field, double lo_exclusive, double hi_inclusive) const {
        const json& v = need(field);
        if (!v.is_number() || !(v.get<double>() > lo_exclusive) ||
            !(v.get<double>() <= hi_inclusive))
            fail(field, "is " + v.dump() + ", expected a number in (" + json(lo_exclusive).dump() +
                            ", " + json(hi_inclusive).dump() + "]");
        return v.get<double>();
    }
    // One entry per argument or output: a list (of names, or of objects), or an object whose
    // keys are the names ({"xyz": "[1,N,3] float32", ...}).
    void arity(const std::string& field, size_t n) const {
        const json& v = need(field);
        if (!(v.is_array() || v.is_object()) || v.size() != n)
            fail(field, "is " + v.dump() + ", expected " + std::to_string(n) +
                            " entries (one per " + (field == "inputs" ? "argument" : "output") +
                            "): a list of names or an object keyed by name");
    }
};

std::vector<std::string> features_of(const Fields& f) {
    const json& v = f.need("features");
    if (!v.is_array()) f.fail("features", "is " + v.dump() + ", expected a list of names");
    std::vector<std::string> names;
    for (const auto& e : v) {
        const auto& known = known_features();
        if (!e.is_string() || std::find(known.begin(), known.end(), e) == known.end())
            f.fail("features", "has " + e.dump() + ", expected names among nx, ny, nz, curv");
        if (std::find(names.begin(), names.end(), e.get<std::string>()) != names.end())
            f.fail("features", "names " + e.dump() + " twice");
        names.push_back(e.get<std::string>());
    }
    return names;
}

Preprocess preprocess_of(const Fields& top, ModelKind kind, bool has_features) {
    const json& v = top.need("preprocess");
    if (!v.is_object()) top.fail("preprocess", "is " + v.dump() + ", expected an object");
    const Fields f{v, top.file, "preprocess/"};
    Preprocess p;
    p.points = f.positive_int("points");
    if (kind == ModelKind::detector) {
        p.nodes = f.positive_int("nodes");
        p.node_subset = f.real_in("node_subset", 0.0, 1.0);
    }
    if (kind == ModelKind::upsampler) p.seeds_ratio = f.real_in("seeds_ratio", 0.0, 1e6);
    if (has_features || v.contains("normal_radius_m"))
        p.normal_radius_m = f.real_in("normal_radius_m", 0.0, 1e30);
    return p;
}

}  // namespace

ModelMeta parse_meta(const std::string& text, const std::string& file, ModelKind expected) {
    json j;
    try {
        j = json::parse(text);
    } catch (const json::exception& e) {
        throw Error(file + ": pcbench.json is not valid JSON (" + e.what() + ")");
    }
    if (!j.is_object()) throw Error(file + ": pcbench.json is not a JSON object");
    const Fields f{j, file, ""};
    const std::string contract = f.str("contract");
    if (contract != kContract)
        f.fail("contract", "is \"" + contract + "\", expected \"" + kContract + "\"");
    ModelMeta m;
    const std::string kind = f.str_in("kind", {"detector", "descriptor", "upsampler"});
    if (kind != to_string(expected))
        f.fail("kind", "is \"" + kind + "\", expected \"" + to_string(expected) + "\"");
    m.kind = expected;
    if (j.contains("name")) m.name = f.str("name");
    const bool upsampler = expected == ModelKind::upsampler;
    f.arity("inputs", upsampler ? 1 : 3);
    f.arity("outputs", expected == ModelKind::detector ? 2 : 1);
    m.features = features_of(f);
    if (upsampler && !m.features.empty())
        f.fail("features", "is " + j.at("features").dump() +
                               ", expected [] (upsamplers take coordinates only)");
    m.frame = f.str_in("frame", {upsampler ? "unit_sphere_patch" : "sensor"});
    m.units = upsampler ? f.str("units") : f.str_in("units", {"m"});
    if (upsampler) {
        m.up_ratio = f.positive_int("up_ratio");
        // 1 would never reach a ratio above 1 (the passes multiply by it); 64 bounds the memory
        // a patch's output reserves.
        if (m.up_ratio < 2 || m.up_ratio > 64)
            f.fail("up_ratio", "is " + std::to_string(m.up_ratio) +
                                   ", expected an integer from 2 to 64 (output points per input "
                                   "point of a patch)");
    }
    if (expected == ModelKind::detector)
        m.ascending = f.str_in("score_order", {"ascending", "descending"}) == "ascending";
    if (expected == ModelKind::descriptor) m.dim = f.positive_int("dim");
    m.preprocess = preprocess_of(f, expected, !m.features.empty());
    return m;
}

}  // namespace pcb::learned
