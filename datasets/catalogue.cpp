#include "datasets/catalogue.hpp"

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <map>
#include <mutex>

#include "core/error.hpp"
#include "core/io.hpp"

namespace pcb {

namespace fs = std::filesystem;

const std::vector<std::string>& catalogue_names() {
    static const std::vector<std::string> names = {"ChineseDragon-10kv",
                                                   "armadillo",
                                                   "bear",
                                                   "blade",
                                                   "bull",
                                                   "bunny00",
                                                   "camel",
                                                   "cow",
                                                   "dino",
                                                   "elephant",
                                                   "elk",
                                                   "fandisk",
                                                   "femur",
                                                   "hand",
                                                   "head",
                                                   "helmet",
                                                   "homer",
                                                   "knot1",
                                                   "lion",
                                                   "man",
                                                   "mushroom",
                                                   "pig",
                                                   "rotor",
                                                   "rotor_small",
                                                   "sphere",
                                                   "triceratops",
                                                   "turbine"};
    return names;
}

std::string cgal_data_archive() {
    if (const char* env = std::getenv("PCB_CGAL_DATA"); env && *env) return env;
    return "/usr/share/doc/libcgal-dev/data.tar.gz";
}

namespace {

std::string cache_dir() {
    if (const char* env = std::getenv("PCB_CACHE_DIR"); env && *env) return env;
    if (const char* xdg = std::getenv("XDG_CACHE_HOME"); xdg && *xdg)
        return std::string(xdg) + "/pcbench";
    if (const char* home = std::getenv("HOME"); home && *home)
        return std::string(home) + "/.cache/pcbench";
    return (fs::temp_directory_path() / "pcbench-cache").string();
}

std::string shell_quote(const std::string& s) {
    std::string out = "'";
    for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return out + "'";
}

void check_name(const std::string& name) {
    for (const auto& n : catalogue_names())
        if (n == name) return;
    std::string known;
    for (const auto& n : catalogue_names()) known += (known.empty() ? "" : ", ") + n;
    throw Error("mesh catalogue: unknown mesh '" + name + "'; known: " + known);
}

std::mutex extract_mutex;

}  // namespace

std::string catalogue_mesh_path(const std::string& name) {
    check_name(name);
    const fs::path target = fs::path(cache_dir()) / "meshes" / (name + ".off");
    std::lock_guard<std::mutex> lock(extract_mutex);
    if (fs::exists(target)) return target.string();
    const std::string archive = cgal_data_archive();
    if (!fs::exists(archive))
        throw Error("mesh catalogue: " + archive +
                    " is missing; install the Debian package libcgal-demo "
                    "(apt-get install libcgal-demo) or set PCB_CGAL_DATA");
    // Extract into a private folder, then rename: concurrent processes never see half a file.
    const fs::path tmp = fs::path(cache_dir()) / (".extract-" + std::to_string(::getpid()));
    fs::create_directories(tmp);
    fs::create_directories(target.parent_path());
    const std::string member = "data/meshes/" + name + ".off";
    const std::string cmd = "tar -xzf " + shell_quote(archive) + " -C " +
                            shell_quote(tmp.string()) + " " + shell_quote(member) + " 2>/dev/null";
    const int rc = std::system(cmd.c_str());
    std::error_code ec;
    if (rc != 0 || !fs::exists(tmp / member)) {
        fs::remove_all(tmp, ec);
        throw Error("mesh catalogue: cannot extract " + member + " from " + archive);
    }
    fs::rename(tmp / member, target, ec);
    fs::remove_all(tmp, ec);
    if (ec && !fs::exists(target))
        throw Error("mesh catalogue: cannot move the extracted mesh to " + target.string());
    return target.string();
}

std::shared_ptr<const Mesh> catalogue_mesh(const std::string& name) {
    static std::mutex mutex;
    static std::map<std::string, std::shared_ptr<const Mesh>> loaded;
    const std::string path = catalogue_mesh_path(name);
    std::lock_guard<std::mutex> lock(mutex);
    auto& slot = loaded[name];
    if (!slot) slot = std::make_shared<const Mesh>(read_mesh(path));
    return slot;
}

}  // namespace pcb
