#include "harness/manifest_util.hpp"

namespace pcb::detail {

std::string pointer_token(const std::string& key) {
    std::string out;
    for (char c : key)
        out += c == '~' ? std::string("~0") : c == '/' ? std::string("~1") : std::string(1, c);
    return out;
}

void fail(const std::string& file, const std::string& pointer, const std::string& what) {
    throw ManifestError(file + ": " + (pointer.empty() ? "/" : pointer) + ": " + what);
}

void check_keys(const ojson& obj, const std::vector<std::string>& allowed, const std::string& file,
                const std::string& pointer) {
    if (!obj.is_object()) fail(file, pointer, "expected an object, got " + obj.dump());
    for (const auto& [key, value] : obj.items()) {
        bool ok = false;
        for (const auto& a : allowed) ok = ok || a == key;
        if (ok) continue;
        std::string list;
        for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
        fail(file, pointer + "/" + pointer_token(key), "unknown key; expected one of: " + list);
    }
}

json to_sorted(const ojson& v) { return json::parse(v.dump()); }

}  // namespace pcb::detail
