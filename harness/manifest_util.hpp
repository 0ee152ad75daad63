// Small helpers shared by manifest parsing and plan expansion.
#pragma once

#include <string>
#include <vector>

#include "core/error.hpp"
#include "harness/manifest.hpp"

namespace pcb::detail {

/// Escapes one JSON-pointer token (RFC 6901: '~' -> "~0", '/' -> "~1").
std::string pointer_token(const std::string& key);

[[noreturn]] void fail(const std::string& file, const std::string& pointer,
                       const std::string& what);

/// Fails when `obj` is not an object or has a key outside `allowed`.
void check_keys(const ojson& obj, const std::vector<std::string>& allowed, const std::string& file,
                const std::string& pointer);

/// Converts an ordered JSON value to the sorted form that Params and run ids use.
json to_sorted(const ojson& v);

}  // namespace pcb::detail
