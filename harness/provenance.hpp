// Provenance block of every record (docs/design.md "Runs, records, store").
#pragma once

#include <string>

#include "harness/manifest.hpp"

namespace pcb {

/// UTC time as ISO 8601 with milliseconds ("2026-12-12T17:33:28.123Z").
std::string utc_now_iso();

/// This machine's host name ("unknown" when it cannot be read).
std::string host_name();

/// git commit (+dirty), pcbench version, compiler, PCL/Open3D/CGAL versions, host, and the given
/// threads, seed and start/end times.
ojson provenance(int threads, uint64_t seed, const std::string& start, const std::string& end);

}  // namespace pcb
