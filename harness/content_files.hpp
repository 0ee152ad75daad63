// Content hashes of the files a stage configuration names, so that editing a script or a model
// re-runs the stages that use it (identity.hpp: StageConfig::files enters the run id).
//
// - A `command` parameter (ParamContent::command): each word of the shell command that names a
//   regular file — as the shell would find it: absolute, or relative to the working directory
//   (PlanOrigin::work_dir) —
//   lying inside the repository (core/fs.hpp repository_root) or the manifest's folder. System
//   programs (/usr/bin/python3) are outside both and do not enter, so run ids are the same on
//   every machine with the same scripts. Words holding a placeholder ({input}, $VAR, a glob)
//   and the word after `>` / `>>` (a file the command writes) are skipped; quotes are removed;
//   `--opt=path` is read as `path`. A file the command writes through an option (`--log
//   run.log`) would enter once it exists: write such files under {output}'s folder or /tmp.
// - A `file_list` parameter (ParamContent::file_list, e.g. external methods' `files`): comma-
//   separated paths, each relative to the working directory or else to the manifest's folder;
//   each must be a regular file (else a ManifestError naming the parameter).
// - A `model` parameter (ParamContent::model, the learned methods'): the path resolved as the
//   runtime resolves it (core/model_path.hpp: absolute as given, else under $PCB_MODELS_DIR or the
//   repository's models/). A missing model enters nothing; the run then fails naming the path.
// Keys are the paths as written in the manifest; values the SHA-256 of the content.
#pragma once

#include <string>
#include <vector>

#include "core/params.hpp"
#include "harness/plan.hpp"

namespace pcb {

/// The words of a shell command that may be paths (see above).
std::vector<std::string> command_words(const std::string& command);

/// {path as written: sha256} for every file `params` names; `where` prefixes errors
/// ("<file>: <pointer>/params").
json named_file_hashes(const std::vector<ParamSpec>& specs, const Params& params,
                       const PlanOrigin& origin, const std::string& where);

}  // namespace pcb
