#include "core/model_path.hpp"

#include <cstdlib>
#include <filesystem>

#include "core/error.hpp"
#include "core/fs.hpp"

namespace pcb {

std::string models_dir() {
    if (const char* env = std::getenv("PCB_MODELS_DIR"); env && *env) return env;
    const std::string repo = repository_root();
    return repo.empty() ? std::string() : (std::filesystem::path(repo) / "models").string();
}

std::string resolve_model_path(const std::string& model) {
    if (model.empty()) throw Error("model path is empty");
    const std::filesystem::path p(model);
    if (p.is_absolute()) return p.lexically_normal().string();
    const std::string dir = models_dir();
    if (dir.empty())
        throw Error("model '" + model +
                    "' is relative, but there is no models folder: set PCB_MODELS_DIR (or "
                    "PCB_REPO_ROOT), or give an absolute path");
    return (std::filesystem::path(dir) / p).lexically_normal().string();
}

}  // namespace pcb
