#include "core/params.hpp"

#include <cctype>
#include <cmath>
#include <cstdint>
#include <sstream>

#include "core/error.hpp"

namespace pcb {

const char* to_string(ParamType t) {
    switch (t) {
        case ParamType::boolean:
            return "bool";
        case ParamType::integer:
            return "int";
        case ParamType::real:
            return "real";
        case ParamType::string:
            return "string";
        case ParamType::scalar:
            return "scalar";
    }
    return "?";
}

namespace {
// The shortest %g form (at least 6 significant digits) that reads back as v: "0.5", "1e-06",
// "2147483648" rather than "2.14748e+09".
std::string num(double v) {
    for (int digits = 6;; ++digits) {
        std::ostringstream ss;
        ss.precision(digits);
        ss << v;
        if (digits >= 17 || std::stod(ss.str()) == v) return ss.str();
    }
}
}  // namespace

std::string Constraint::describe() const {
    if (choices_from) return choices_name;
    if (!choices.empty()) {
        std::string s = "one of ";
        for (size_t i = 0; i < choices.size(); ++i) s += (i ? "|" : "") + choices[i];
        return s;
    }
    if (min && max)
        return std::string("in ") + (min_exclusive ? "(" : "[") + num(*min) + ", " + num(*max) +
               (max_exclusive ? ")" : "]");
    if (min) return (min_exclusive ? "> " : ">= ") + num(*min);
    if (max) return (max_exclusive ? "< " : "<= ") + num(*max);
    return "any";
}

Constraint any() { return {}; }
Constraint positive() {
    Constraint c;
    c.min = 0.0;
    c.min_exclusive = true;
    return c;
}
Constraint at_least(double lo) {
    Constraint c;
    c.min = lo;
    return c;
}
Constraint in_range(double lo, double hi) {
    Constraint c;
    c.min = lo;
    c.max = hi;
    return c;
}
Constraint in_open_closed(double lo, double hi) {
    Constraint c = in_range(lo, hi);
    c.min_exclusive = true;
    return c;
}
Constraint one_of(std::vector<std::string> choices) {
    Constraint c;
    c.choices = std::move(choices);
    return c;
}
Constraint one_of_lazy(std::function<std::vector<std::string>()> choices, std::string what) {
    Constraint c;
    c.choices_from = std::move(choices);
    c.choices_name = std::move(what);
    return c;
}

std::string ParamSpec::check(json& value) const {
    const std::string expected =
        std::string("expected ") + to_string(type) +
        (constraint.describe() == "any" ? "" : " " + constraint.describe());
    switch (type) {
        case ParamType::boolean:
            return value.is_boolean() ? "" : expected + ", got " + value.dump();
        case ParamType::string: {
            if (!value.is_string()) return expected + ", got " + value.dump();
            const std::vector<std::string> choices =
                constraint.choices_from ? constraint.choices_from() : constraint.choices;
            if (choices.empty()) return "";
            for (const auto& c : choices)
                if (value.get<std::string>() == c) return "";
            if (!constraint.choices_from) return expected + ", got " + value.dump();
            std::string known;  // a lazy list is named, not spelled, in describe(): spell it here
            for (const auto& c : choices) known += (known.empty() ? "" : "|") + c;
            return expected + " (" + known + "), got " + value.dump();
        }
        case ParamType::integer:
            // Integers are int64: refuse what does not fit instead of wrapping it.
            if (value.is_number_float()) {
                const double v = value.get<double>();
                if (!std::isfinite(v) || std::floor(v) != v || std::fabs(v) >= 9.2e18)
                    return expected + ", got " + value.dump();
                value = static_cast<int64_t>(v);
            } else if (value.is_number_unsigned()) {
                if (value.get<uint64_t>() > static_cast<uint64_t>(INT64_MAX))
                    return expected + ", got " + value.dump();
                value = static_cast<int64_t>(value.get<uint64_t>());
            } else if (!value.is_number_integer()) {
                return expected + ", got " + value.dump();
            }
            break;
        case ParamType::real:
            if (!value.is_number()) return expected + ", got " + value.dump();
            value = value.get<double>();
            if (!std::isfinite(value.get<double>())) return expected + ", got " + value.dump();
            break;
        case ParamType::scalar:
            // Kept as given: a bool, a string, an int64 or a finite real.
            if (value.is_boolean() || value.is_string()) return "";
            if (value.is_number_unsigned() &&
                value.get<uint64_t>() <= static_cast<uint64_t>(INT64_MAX))
                value = static_cast<int64_t>(value.get<uint64_t>());
            if (value.is_number_integer() && !value.is_number_unsigned()) return "";
            if (value.is_number_float() && std::isfinite(value.get<double>())) return "";
            return "expected a scalar (bool, int, real or string), got " + value.dump();
    }
    const double v = value.get<double>();
    const auto& c = constraint;
    const bool low = c.min && (c.min_exclusive ? v <= *c.min : v < *c.min);
    const bool high = c.max && (c.max_exclusive ? v >= *c.max : v > *c.max);
    if (low || high) return expected + ", got " + value.dump();
    return "";
}

ParamSpec param(std::string name, double def, Constraint c, std::string doc, std::string unit) {
    return {std::move(name), ParamType::real, def, std::move(c), std::move(doc), std::move(unit)};
}
ParamSpec param(std::string name, int def, Constraint c, std::string doc, std::string unit) {
    return {std::move(name), ParamType::integer, def,
            std::move(c),    std::move(doc),     std::move(unit)};
}
ParamSpec param(std::string name, bool def, std::string doc) {
    return {std::move(name), ParamType::boolean, def, any(), std::move(doc), ""};
}
ParamSpec param(std::string name, const char* def, Constraint c, std::string doc) {
    return {std::move(name), ParamType::string, std::string(def), std::move(c), std::move(doc), ""};
}

ParamSpec names_files(ParamSpec spec, ParamContent content) {
    spec.content = content;
    return spec;
}

ParamSpec extra_params(std::string doc) {
    return {"*", ParamType::scalar, json(), any(), std::move(doc), ""};
}

bool is_identifier(const std::string& name) {
    if (name.empty() || std::isdigit(static_cast<unsigned char>(name[0]))) return false;
    for (char c : name)
        if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_')) return false;
    return true;
}

const ParamSpec* find_param(const std::vector<ParamSpec>& specs, const std::string& name) {
    const ParamSpec* wildcard = nullptr;
    for (const auto& s : specs) {
        if (is_wildcard(s)) {
            wildcard = &s;
        } else if (s.name == name) {
            return &s;
        }
    }
    return wildcard && is_identifier(name) ? wildcard : nullptr;
}

const json& Params::at(const std::string& name) const {
    auto it = values_.find(name);
    if (it == values_.end()) throw Error("parameter '" + name + "' is not declared");
    return *it;
}
double Params::real(const std::string& name) const { return at(name).get<double>(); }
int64_t Params::integer(const std::string& name) const { return at(name).get<int64_t>(); }
bool Params::boolean(const std::string& name) const { return at(name).get<bool>(); }
std::string Params::str(const std::string& name) const { return at(name).get<std::string>(); }

Params resolve_params(const std::vector<ParamSpec>& specs, const json& given,
                      const std::string& where) {
    if (!given.is_object()) throw ManifestError(where + ": expected an object of parameters");
    json out = json::object();
    for (const auto& [key, value] : given.items()) {
        const ParamSpec* spec = find_param(specs, key);
        if (!spec) {
            std::string known;
            for (const auto& s : specs) known += (known.empty() ? "" : ", ") + s.name;
            throw ManifestError(where + "/" + key + ": unknown parameter; known: " +
                                (known.empty() ? "(none)" : known));
        }
        json v = value;
        const std::string problem = spec->check(v);
        if (!problem.empty()) throw ManifestError(where + "/" + key + ": " + problem);
        out[key] = v;
    }
    for (const auto& s : specs)
        if (!is_wildcard(s) && !out.contains(s.name)) out[s.name] = s.default_value;
    json identity = out;
    for (const auto& s : specs)
        if (!is_wildcard(s) && !s.identity_when_default && out.at(s.name) == s.default_value)
            identity.erase(s.name);
    return Params(out, identity);
}

ParamSpec added_later(ParamSpec spec) {
    spec.identity_when_default = false;
    return spec;
}

json parse_assignments(const std::vector<std::string>& assignments) {
    json out = json::object();
    for (const auto& a : assignments) {
        const auto eq = a.find('=');
        if (eq == std::string::npos || eq == 0)
            throw ManifestError("--param " + a + ": expected key=value");
        const std::string key = a.substr(0, eq), text = a.substr(eq + 1);
        json v = json::parse(text, nullptr, false);
        if (v.is_discarded() || v.is_object() || v.is_array() || v.is_null()) v = text;
        out[key] = v;
    }
    return out;
}

}  // namespace pcb
