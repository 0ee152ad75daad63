// Where a `model` parameter (ParamContent::model: a TorchScript model of methods/learned/) points:
// the same rule for the runtime that loads it and for the run id that hashes it
// (harness/content_files.cpp), so both always read the same file.
#pragma once

#include <string>

namespace pcb {

/// The folder relative `model` parameters resolve against: $PCB_MODELS_DIR when set and not
/// empty, else `<repository_root()>/models` (core/fs.hpp: found from the executable's location,
/// or $PCB_REPO_ROOT); "" when neither exists (an installed binary without PCB_MODELS_DIR).
std::string models_dir();

/// `model` as a path: an absolute path as given; a relative one joined to models_dir(). Throws
/// pcb::Error naming the parameter value when it is empty, or relative while models_dir() is "".
/// Does not check that the file exists.
std::string resolve_model_path(const std::string& model);

}  // namespace pcb
