// File helpers: atomic writes (temporary file in the same folder, then rename) so a killed
// process never leaves a half-written file under the final name.
#pragma once

#include <functional>
#include <ostream>
#include <string>

namespace pcb {

/// Writes through `fill` into `<path>.tmp-<host>-<pid>-<n>` in the same folder, flushes, and
/// renames it to `path`. Creates parent folders. Throws pcb::Error naming `path` on any failure and
/// removes the temporary file.
void atomic_write(const std::string& path, const std::function<void(std::ostream&)>& fill,
                  bool binary = false);

/// Same, for a ready string.
void atomic_write_string(const std::string& path, const std::string& content);

/// Whole file as a string; throws pcb::Error naming the file when it cannot be read.
std::string read_file(const std::string& path);

/// True when `name` is a temporary file left by atomic_write.
bool is_atomic_temp_name(const std::string& name);

/// Lower-cased extension with the dot (".ply"), or "" when none.
std::string lower_extension(const std::string& path);

/// The pcbench source tree this binary belongs to, found whatever the working directory:
/// $PCB_REPO_ROOT when set, else the nearest folder above the running executable that holds
/// experiments/quickstart.json and harness/main.cpp (build/pcbench, build/tests/pcb_tests);
/// "" when there is none (an installed binary).
std::string repository_root();

/// Whether `path` lies inside folder `dir` (both made absolute and normalised, symlinks
/// resolved where they exist).
bool is_inside(const std::string& path, const std::string& dir);

}  // namespace pcb
