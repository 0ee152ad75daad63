#include "harness/expand.hpp"

#include "harness/manifest_util.hpp"

namespace pcb::detail {

namespace {

// The declared spec of that name, or the wildcard (extra_params) of a method that has one.
const ParamSpec* find_spec(const std::vector<ParamSpec>& specs, const std::string& name) {
    return find_param(specs, name);
}

// Validates {"name": [v0, v1, ...]} of grid or zip; returns name -> normalised values.
std::vector<std::pair<std::string, std::vector<json>>> read_lists(
    const ojson& lists, const std::vector<ParamSpec>& specs, const std::string& file,
    const std::string& pointer, const std::string& owner) {
    if (!lists.is_object()) fail(file, pointer, "expected an object {parameter: [values]}");
    std::vector<std::pair<std::string, std::vector<json>>> out;
    for (const auto& [name, values] : lists.items()) {
        const std::string p = pointer + "/" + pointer_token(name);
        if (!values.is_array()) fail(file, p, "expected a list of values, got " + values.dump());
        if (values.empty()) fail(file, p, "expected a non-empty list of values");
        std::vector<json> checked;
        for (size_t j = 0; j < values.size(); ++j)
            checked.push_back(
                check_value(specs, name, values[j], file, p + "/" + std::to_string(j), owner));
        out.emplace_back(name, std::move(checked));
    }
    return out;
}

}  // namespace

json check_value(const std::vector<ParamSpec>& specs, const std::string& name, const ojson& value,
                 const std::string& file, const std::string& pointer, const std::string& owner) {
    const ParamSpec* spec = find_spec(specs, name);
    if (!spec) {
        std::string known;
        for (const auto& s : specs) known += (known.empty() ? "" : ", ") + s.name;
        fail(file, pointer,
             "'" + owner + "' has no parameter '" + name +
                 "'; known: " + (known.empty() ? "(none)" : known));
    }
    json v = to_sorted(value);
    const std::string problem = spec->check(v);
    if (!problem.empty()) fail(file, pointer, problem + " for '" + owner + "." + name + "'");
    return v;
}

std::vector<Expanded> expand_entry(const ojson& entry, const std::vector<ParamSpec>& specs,
                                   const std::string& file, const std::string& pointer) {
    const std::string owner = entry.value("method", entry.value("generator", std::string("?")));
    json fixed = json::object();
    if (entry.contains("params")) {
        const auto& params = entry["params"];
        if (!params.is_object()) fail(file, pointer + "/params", "expected an object");
        for (const auto& [name, value] : params.items())
            fixed[name] = check_value(specs, name, value, file,
                                      pointer + "/params/" + pointer_token(name), owner);
    }
    std::vector<std::pair<std::string, std::vector<json>>> grid, zip;
    if (entry.contains("grid"))
        grid = read_lists(entry["grid"], specs, file, pointer + "/grid", owner);
    if (entry.contains("zip")) zip = read_lists(entry["zip"], specs, file, pointer + "/zip", owner);

    std::vector<std::string> varying;
    auto claim = [&](const std::string& name, const std::string& where) {
        if (fixed.contains(name)) fail(file, where, "'" + name + "' is also set in params");
        for (const auto& v : varying)
            if (v == name) fail(file, where, "'" + name + "' is varied twice (grid and zip)");
        varying.push_back(name);
    };
    for (const auto& [name, values] : zip) {
        claim(name, pointer + "/zip/" + pointer_token(name));
        if (values.size() != zip.front().second.size())
            fail(file, pointer + "/zip/" + pointer_token(name),
                 "has " + std::to_string(values.size()) + " values but '" + zip.front().first +
                     "' has " + std::to_string(zip.front().second.size()) +
                     "; zip lists must have equal lengths");
    }
    for (const auto& [name, values] : grid) claim(name, pointer + "/grid/" + pointer_token(name));
    varying.clear();  // checked above; now in manifest order, for default labels
    for (const auto& [key, lists] : entry.items())
        if (key == "grid" || key == "zip")
            for (const auto& [name, values] : lists.items()) varying.push_back(name);

    // zip rows (outer) x grid product (inner, last key fastest).
    std::vector<json> combos{fixed};
    if (!zip.empty()) {
        std::vector<json> next;
        for (size_t r = 0; r < zip.front().second.size(); ++r) {
            json c = fixed;
            for (const auto& [name, values] : zip) c[name] = values[r];
            next.push_back(c);
        }
        combos = next;
    }
    for (const auto& [name, values] : grid) {
        std::vector<json> next;
        for (const auto& c : combos)
            for (const auto& v : values) {
                json d = c;
                d[name] = v;
                next.push_back(d);
            }
        combos = next;
    }
    std::vector<Expanded> out;
    for (auto& c : combos) out.push_back({c, varying});
    return out;
}

}  // namespace pcb::detail
