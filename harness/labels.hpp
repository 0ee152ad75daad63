// Labels of runs and table cells: values formatted for people, and "{name}" templates filled
// from a run's parameters or axes ("GNG {neurons}n").
#pragma once

#include <string>

#include "harness/plan.hpp"

namespace pcb {

/// Formats a value for labels and tables: strings as is, numbers in shortest round-trip form.
std::string format_value(const ojson& v);

/// A run's label from its axes: the dataset's label, its item and each stage's label, joined by
/// " / " (no "|": it goes into Markdown table cells; the item keeps two shapes of one dataset
/// entry apart).
std::string run_label(const ojson& axes);

/// Replaces "{key}" in `templ` by values[key]; an unknown key is a pcb::ManifestError naming
/// `where` and the known keys.
std::string fill_braces(const std::string& templ, const ojson& values, const std::string& where);

}  // namespace pcb
