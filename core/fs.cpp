#include "core/fs.hpp"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/error.hpp"

namespace pcb {

namespace fs = std::filesystem;

namespace {
std::atomic<uint64_t> temp_counter{0};

// This machine's name as a file-name word (letters, digits, '-' and '.' kept).
const std::string& temp_host() {
    static const std::string host = [] {
        char buf[256] = {};
        std::string h = ::gethostname(buf, sizeof buf - 1) == 0 ? buf : "host";
        for (char& c : h)
            if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '.')) c = '_';
        return h.empty() ? std::string("host") : h;
    }();
    return host;
}
}  // namespace

void atomic_write(const std::string& path, const std::function<void(std::ostream&)>& fill,
                  bool binary) {
    const fs::path target(path);
    std::error_code ec;
    if (target.has_parent_path()) fs::create_directories(target.parent_path(), ec);
    // The host too: processes of two machines sharing a folder may have the same pid.
    const std::string tmp = path + ".tmp-" + temp_host() + "-" + std::to_string(::getpid()) + "-" +
                            std::to_string(temp_counter.fetch_add(1));
    try {
        errno = 0;
        std::ofstream out(tmp, binary ? std::ios::binary | std::ios::trunc : std::ios::trunc);
        if (!out)
            throw Error(path + ": cannot open '" + tmp + "' for writing" +
                        (errno != 0 ? std::string(": ") + std::strerror(errno) : std::string()));
        fill(out);
        out.flush();
        if (!out) throw Error(path + ": write failed (disk full?)");
        out.close();
        if (std::rename(tmp.c_str(), path.c_str()) != 0)
            throw Error(path + ": cannot rename temporary file into place");
    } catch (...) {
        fs::remove(tmp, ec);
        throw;
    }
}

void atomic_write_string(const std::string& path, const std::string& content) {
    atomic_write(
        path, [&](std::ostream& out) { out << content; }, true);
}

std::string read_file(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw Error(path + ": cannot open for reading");
    std::ostringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

bool is_atomic_temp_name(const std::string& name) {
    return name.find(".tmp-") != std::string::npos;
}

std::string lower_extension(const std::string& path) {
    std::string ext = fs::path(path).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return std::tolower(c); });
    return ext;
}

std::string repository_root() {
    if (const char* env = std::getenv("PCB_REPO_ROOT"); env && *env) return env;
    static const std::string found = [] {  // the executable does not move while it runs
        std::error_code ec;
        fs::path dir = fs::read_symlink("/proc/self/exe", ec).parent_path();
        for (; !ec && !dir.empty(); dir = dir.parent_path()) {
            // Own error codes: a missing file sets one (ENOENT), which must not end the walk up.
            std::error_code missing;
            if (fs::is_regular_file(dir / "experiments" / "quickstart.json", missing) &&
                fs::is_regular_file(dir / "harness" / "main.cpp", missing))
                return dir.string();
            if (dir == dir.root_path()) break;
        }
        return std::string();
    }();
    return found;
}

bool is_inside(const std::string& path, const std::string& dir) {
    std::error_code ec;
    const fs::path p = fs::weakly_canonical(fs::absolute(path), ec);
    const fs::path d = fs::weakly_canonical(fs::absolute(dir), ec);
    if (ec || d.empty()) return false;
    auto pi = p.begin();
    for (auto di = d.begin(); di != d.end(); ++di, ++pi) {
        if (di->empty()) continue;  // a trailing separator
        if (pi == p.end() || *pi != *di) return false;
    }
    return true;
}

}  // namespace pcb
