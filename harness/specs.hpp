// Table and plot specs of a manifest: parsed and checked against the plan's axes and metrics.
#pragma once

#include "harness/manifest.hpp"

namespace pcb::detail {

/// Reads "tables" and "plots" of manifest `m` into `plan` (whose runs and metrics are set).
void read_report_specs(const ojson& m, const std::string& file, Plan& plan);

/// Whether one of the plan's metrics reports the value `value_name`.
bool plan_reports(const Plan& plan, const std::string& value_name);

/// File-name form of a title: lowercase letters, digits and '_'.
std::string slug(const std::string& title);

}  // namespace pcb::detail
