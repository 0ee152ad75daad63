// Expansion of one method or dataset entry: params + grid (cartesian) + zip (lock-step), each
// value checked against the parameter schema at its own JSON pointer.
#pragma once

#include <string>
#include <vector>

#include "harness/manifest.hpp"

namespace pcb::detail {

struct Expanded {
    json given;                        // parameter values set by params/grid/zip (unresolved)
    std::vector<std::string> varying;  // names set by grid or zip, in manifest order
};

std::vector<Expanded> expand_entry(const ojson& entry, const std::vector<ParamSpec>& specs,
                                   const std::string& file, const std::string& pointer);

/// Checks one value against the spec named `name`, failing at `pointer`; returns the normalised
/// value. Unknown names fail listing the known ones.
json check_value(const std::vector<ParamSpec>& specs, const std::string& name, const ojson& value,
                 const std::string& file, const std::string& pointer, const std::string& owner);

}  // namespace pcb::detail
