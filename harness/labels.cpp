#include "harness/labels.hpp"

#include "core/error.hpp"

namespace pcb {

std::string format_value(const ojson& v) {
    if (v.is_string()) return v.get<std::string>();
    return v.dump();
}

std::string fill_braces(const std::string& templ, const ojson& values, const std::string& where) {
    std::string out;
    for (size_t i = 0; i < templ.size(); ++i) {
        if (templ[i] != '{') {
            out += templ[i];
            continue;
        }
        const size_t close = templ.find('}', i);
        if (close == std::string::npos)
            throw ManifestError(where + ": unclosed '{' in \"" + templ + "\"");
        const std::string key = templ.substr(i + 1, close - i - 1);
        if (!values.contains(key)) {
            std::string known;
            for (const auto& [k, v] : values.items()) known += (known.empty() ? "" : ", ") + k;
            throw ManifestError(where + ": \"" + templ + "\" names {" + key + "}; known: " + known);
        }
        out += format_value(values[key]);
        i = close;
    }
    return out;
}

std::string run_label(const ojson& axes) {
    std::string s;
    for (const auto& [k, v] : axes.items())
        if (k.find('.') == std::string::npos || k == "dataset.item")
            s += (s.empty() ? "" : " / ") + format_value(v);
    return s;
}

}  // namespace pcb
