// Typed parameter schema: every method, metric and dataset generator declares its parameters
// (name, type, default, range or choices, unit, one-line doc). The schema validates manifests
// before any run, prints `pcbench list`, and resolves defaults.
#pragma once

#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

namespace pcb {

using json = nlohmann::json;

/// `scalar`: only the wildcard spec (extra_params): a bool, int, real or string.
enum class ParamType { boolean, integer, real, string, scalar };
const char* to_string(ParamType t);

/// Allowed values of one parameter.
struct Constraint {
    std::optional<double> min, max;
    bool min_exclusive = false, max_exclusive = false;
    std::vector<std::string> choices;  // strings only
    /// Strings only: choices known at validation time, not at registration (e.g. the mesh
    /// catalogue, which registration must not read). `choices_name` names them in describe().
    /// An empty list accepts any string (the source is unavailable; using the value then fails
    /// with the source's own error).
    std::function<std::vector<std::string>()> choices_from;
    std::string choices_name;
    std::string describe() const;  // "> 0", "in [0, 1]", "one of a|b", "any"
};

Constraint any();
Constraint positive();                            // > 0
Constraint at_least(double lo);                   // >= lo
Constraint in_range(double lo, double hi);        // [lo, hi]
Constraint in_open_closed(double lo, double hi);  // (lo, hi]
Constraint one_of(std::vector<std::string> choices);
/// One of the names `choices()` gives when a value is checked; `what` names them ("a catalogue
/// mesh name").
Constraint one_of_lazy(std::function<std::vector<std::string>()> choices, std::string what);

/// Whether a string parameter names files whose content enters the run id (harness/
/// content_files.hpp): a shell `command` (its words that name a file under the repository or the
/// manifest's folder: scripts, models; not system programs) or a comma-separated `file_list`
/// (each must exist), or a `model` path (a TorchScript model: absolute, else relative to
/// $PCB_MODELS_DIR or the repository's models/ folder, core/model_path.hpp).
enum class ParamContent { none, command, file_list, model };

struct ParamSpec {
    std::string name;
    ParamType type = ParamType::real;
    json default_value;
    Constraint constraint;
    std::string doc;
    std::string unit;  // "m", "deg", "points", "" when unitless
    ParamContent content = ParamContent::none;
    /// false for a parameter added after runs were recorded (added_later): while it holds its
    /// default it stays out of every identity (dataset keys, data seeds, run ids).
    bool identity_when_default = true;

    /// Checks and normalises one value (an integer given for a real becomes a real; a real with
    /// an integral value given for an integer becomes an integer). Returns an empty string when
    /// valid, else what was expected.
    std::string check(json& value) const;
};

ParamSpec param(std::string name, double def, Constraint c, std::string doc, std::string unit = "");
ParamSpec param(std::string name, int def, Constraint c, std::string doc, std::string unit = "");
ParamSpec param(std::string name, bool def, std::string doc);
ParamSpec param(std::string name, const char* def, Constraint c, std::string doc);
/// A string default needs a constraint (any() for free text): without this, the literal would
/// silently convert to the bool overload.
ParamSpec param(std::string name, const char* def, std::string doc) = delete;

/// `spec` marked as naming files (ParamContent), e.g. `names_files(param("command", ...),
/// ParamContent::command)`.
ParamSpec names_files(ParamSpec spec, ParamContent content);

/// `spec` marked as added to a method, metric or dataset generator after runs were recorded:
/// while its value equals its default it is left out of the identities (Params::identity_values:
/// dataset keys, hence data seeds, and run ids), so adding it changes neither the ids nor the
/// data of the runs that do not set it; set to any other value it enters like every parameter.
/// The default must be the old behaviour.
ParamSpec added_later(ParamSpec spec);

/// The wildcard spec, named "*": a method whose spec list holds it accepts parameters of any
/// other name that is an identifier ([A-Za-z_][A-Za-z0-9_]*) with a scalar value (bool, int,
/// real or string; not null, an object or a list). Such extras are kept as given (an integer
/// stays an integer, a real a real), can be varied by grid, zip and sweep like declared ones,
/// appear in the stage's axes and enter the run id; a name the manifest does not give is simply
/// absent (the wildcard has no default). `doc` says what the method does with them (`pcbench
/// list` prints it as "* (scalar, ...)").
ParamSpec extra_params(std::string doc);
inline bool is_wildcard(const ParamSpec& spec) { return spec.name == "*"; }
/// [A-Za-z_][A-Za-z0-9_]*: the names extra parameters (and command placeholders) may have.
bool is_identifier(const std::string& name);

/// The spec that governs parameter `name`: the one of that name, else the wildcard when the list
/// has one and `name` is an identifier, else null.
const ParamSpec* find_param(const std::vector<ParamSpec>& specs, const std::string& name);

class Params;
Params resolve_params(const std::vector<ParamSpec>& specs, const json& given,
                      const std::string& where);

/// Resolved parameters: every declared name present, typed and in range (plus the extras a
/// wildcard spec let through). They come out of resolve_params only, so a method, metric or
/// dataset never sees a value its schema refused; a default-constructed Params is the
/// resolution of an empty schema.
class Params {
public:
    Params() = default;
    double real(const std::string& name) const;
    int64_t integer(const std::string& name) const;
    bool boolean(const std::string& name) const;
    std::string str(const std::string& name) const;
    const json& values() const { return values_; }
    /// values() without the added_later parameters that hold their defaults: what enters
    /// dataset keys and run ids (harness/identity.cpp).
    const json& identity_values() const { return identity_; }

private:
    Params(json values, json identity)
        : values_(std::move(values)), identity_(std::move(identity)) {}
    friend Params resolve_params(const std::vector<ParamSpec>&, const json&, const std::string&);
    const json& at(const std::string& name) const;
    json values_ = json::object();
    json identity_ = json::object();
};

/// Validates `given` (a JSON object) against `specs`, fills defaults, and returns the full set.
/// Throws pcb::ManifestError "<where>/<name>: <what was expected>" for an unknown name
/// (listing the known ones), a wrong type or an out-of-range value. Names not declared are
/// accepted when `specs` holds extra_params() (see there).
Params resolve_params(const std::vector<ParamSpec>& specs, const json& given,
                      const std::string& where);

/// Parses "k=v" command-line assignments into a JSON object (numbers, true/false, else strings).
json parse_assignments(const std::vector<std::string>& assignments);

}  // namespace pcb
