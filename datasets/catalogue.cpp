#include "datasets/catalogue.hpp"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>

#include "core/error.hpp"
#include "core/fs.hpp"
#include "core/io.hpp"
#include "core/memo.hpp"

namespace pcb {

namespace fs = std::filesystem;
using ojson = nlohmann::ordered_json;

const char* to_string(CatalogueKind k) { return k == CatalogueKind::mesh ? "mesh" : "points"; }

std::string cgal_data_archive() {
    if (const char* env = std::getenv("PCB_CGAL_DATA"); env && *env) return env;
    return "/usr/share/doc/libcgal-dev/data.tar.gz";
}

namespace {

// Bump when the index's content for the same files changes (readers, naming, fields): an index of
// another version is rebuilt from the extracted files.
constexpr int kIndexVersion = 2;

std::string cache_dir() {
    if (const char* env = std::getenv("PCB_CACHE_DIR"); env && *env) return env;
    if (const char* xdg = std::getenv("XDG_CACHE_HOME"); xdg && *xdg)
        return std::string(xdg) + "/pcbench";
    if (const char* home = std::getenv("HOME"); home && *home)
        return std::string(home) + "/.cache/pcbench";
    return (fs::temp_directory_path() / "pcbench-cache").string();
}

fs::path catalogue_folder() { return fs::path(cache_dir()) / "cgal-data"; }

std::string shell_quote(const std::string& s) {
    std::string out = "'";
    for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return out + "'";
}

// The archive folders and the kind of their files.
struct Folder {
    const char* name;
    CatalogueKind kind;
    std::vector<std::string> preferred;  // extension order for the bare stem
};
const std::vector<Folder>& folders() {
    static const std::vector<Folder> f = {
        {"meshes", CatalogueKind::mesh, {".off", ".ply", ".obj", ".stl"}},
        {"points_3", CatalogueKind::points, {".xyz", ".ply", ".pwn", ".off"}}};
    return f;
}

size_t extension_rank(const Folder& f, const std::string& ext) {
    const auto it = std::find(f.preferred.begin(), f.preferred.end(), ext);
    return static_cast<size_t>(it - f.preferred.begin());
}

Cloud read_points_file(const std::string& path) {
    if (lower_extension(path) == ".pwn") return read_xyz(path);  // "x y z nx ny nz" lines
    return read_cloud(path);
}

std::string replace_all(std::string s, const std::string& from, const std::string& to) {
    if (from.empty()) return s;
    for (size_t pos = 0; (pos = s.find(from, pos)) != std::string::npos; pos += to.size())
        s.replace(pos, from.size(), to);
    return s;
}

// Names and reads every file under root/<folder>/. Reader errors name the file relative to root
// (root may be the private extraction folder).
std::vector<CatalogueEntry> scan(const fs::path& root) {
    std::vector<CatalogueEntry> out;
    for (const Folder& f : folders()) {
        std::vector<fs::path> files;
        std::error_code ec;
        for (const auto& e : fs::directory_iterator(root / f.name, ec))
            if (e.is_regular_file()) files.push_back(e.path());
        if (ec) throw Error("mesh catalogue: cannot list " + (root / f.name).string());
        // Group by stem; the preferred extension keeps the bare stem.
        std::map<std::string, std::vector<fs::path>> by_stem;
        for (const auto& p : files) by_stem[p.stem().string()].push_back(p);
        std::vector<CatalogueEntry> kind_entries;
        for (auto& [stem, paths] : by_stem) {
            std::sort(paths.begin(), paths.end(), [&](const fs::path& a, const fs::path& b) {
                const size_t ra = extension_rank(f, lower_extension(a.string())),
                             rb = extension_rank(f, lower_extension(b.string()));
                return ra != rb ? ra < rb : a.filename() < b.filename();
            });
            for (size_t k = 0; k < paths.size(); ++k) {
                CatalogueEntry e;
                e.kind = f.kind;
                e.name = k == 0 ? stem : paths[k].filename().string();
                e.file = std::string(f.name) + "/" + paths[k].filename().string();
                const std::string path = paths[k].string();
                try {
                    if (f.kind == CatalogueKind::mesh) {
                        const Mesh m = read_mesh(path);
                        e.vertices = m.vertices.size();
                        e.faces = m.triangles.size();
                    } else {
                        const Cloud c = read_points_file(path);
                        e.vertices = c.size();
                        e.normals = c.has_normals();
                    }
                } catch (const std::exception& ex) {
                    e.error = replace_all(ex.what(), root.string() + "/", "");
                    if (e.error.empty()) e.error = "unreadable";
                }
                kind_entries.push_back(std::move(e));
            }
        }
        std::sort(kind_entries.begin(), kind_entries.end(),
                  [](const CatalogueEntry& a, const CatalogueEntry& b) { return a.name < b.name; });
        for (size_t i = 1; i < kind_entries.size(); ++i)
            if (kind_entries[i].name == kind_entries[i - 1].name)
                throw Error("mesh catalogue: two files named '" + kind_entries[i].name + "' (" +
                            kind_entries[i - 1].file + ", " + kind_entries[i].file + ")");
        for (auto& e : kind_entries) out.push_back(std::move(e));
    }
    return out;
}

std::string index_text(const std::vector<CatalogueEntry>& entries, uintmax_t archive_size) {
    ojson list = ojson::array();
    for (const auto& e : entries) {
        ojson j = {{"name", e.name}, {"kind", to_string(e.kind)}, {"file", e.file}};
        if (e.readable()) {
            j["vertices"] = e.vertices;
            j["faces"] = e.faces;
            if (e.kind == CatalogueKind::points) j["normals"] = e.normals;
        } else {
            j["error"] = e.error;
        }
        list.push_back(std::move(j));
    }
    const ojson index = {{"version", kIndexVersion},
                         {"archive", cgal_data_archive()},
                         {"archive_size", archive_size},
                         {"entries", std::move(list)}};
    return index.dump(1) + "\n";
}

// Parsed index; nullopt-like (false) when absent, unparsable or of another version.
bool read_index(const fs::path& file, std::vector<CatalogueEntry>& entries,
                uintmax_t& archive_size) {
    std::error_code ec;
    if (!fs::exists(file, ec)) return false;
    try {
        const ojson j = ojson::parse(read_file(file.string()));
        if (j.value("version", 0) != kIndexVersion) return false;
        archive_size = j.at("archive_size").get<uintmax_t>();
        entries.clear();
        for (const auto& x : j.at("entries")) {
            CatalogueEntry e;
            e.name = x.at("name").get<std::string>();
            e.kind = x.at("kind").get<std::string>() == "mesh" ? CatalogueKind::mesh
                                                               : CatalogueKind::points;
            e.file = x.at("file").get<std::string>();
            e.vertices = x.value("vertices", size_t{0});
            e.faces = x.value("faces", size_t{0});
            e.normals = x.value("normals", false);
            e.error = x.value("error", std::string());
            entries.push_back(std::move(e));
        }
        return true;
    } catch (const std::exception&) {
        return false;  // a damaged index is rebuilt
    }
}

std::string missing_archive(const std::string& archive) {
    return "mesh catalogue: " + archive +
           " is missing; install the Debian package libcgal-demo "
           "(apt-get install libcgal-demo) or set PCB_CGAL_DATA";
}

uintmax_t file_size_or_zero(const std::string& path) {
    std::error_code ec;
    const auto n = fs::file_size(path, ec);
    return ec ? 0 : n;
}

std::atomic<uint64_t> extract_counter{0};

// Private extraction folders older than an hour were left by killed processes.
void remove_stale_extractions(const fs::path& cache) {
    std::error_code ec;
    const auto now = fs::file_time_type::clock::now();
    for (const auto& e : fs::directory_iterator(cache, ec)) {
        if (e.path().filename().string().rfind(".extract-", 0) != 0) continue;
        const auto t = fs::last_write_time(e.path(), ec);
        if (!ec && now - t > std::chrono::hours(1)) fs::remove_all(e.path(), ec);
    }
}

// Extracts data/meshes and data/points_3 into a private folder, indexes them there and renames
// the folder to `dir`. Losing a race to another process is fine: its folder is kept.
void extract(const fs::path& dir) {
    const std::string archive = cgal_data_archive();
    if (!fs::exists(archive)) throw Error(missing_archive(archive));
    const fs::path tmp = dir.parent_path() / (".extract-" + std::to_string(::getpid()) + "-" +
                                              std::to_string(extract_counter.fetch_add(1)));
    std::error_code ec;
    fs::create_directories(tmp, ec);
    if (ec) throw Error("mesh catalogue: cannot create " + tmp.string() + ": " + ec.message());
    remove_stale_extractions(dir.parent_path());
    try {
        const std::string cmd = "tar -xzf " + shell_quote(archive) + " -C " +
                                shell_quote(tmp.string()) + " data/meshes data/points_3" +
                                " 2>/dev/null";
        const int rc = std::system(cmd.c_str());
        if (rc != 0 || !fs::is_directory(tmp / "data" / "meshes") ||
            !fs::is_directory(tmp / "data" / "points_3"))
            throw Error("mesh catalogue: cannot extract data/meshes and data/points_3 from " +
                        archive);
        const auto entries = scan(tmp / "data");
        atomic_write_string((tmp / "data" / "index.json").string(),
                            index_text(entries, file_size_or_zero(archive)));
        fs::rename(tmp / "data", dir, ec);
        if (ec && !fs::exists(dir / "index.json"))
            throw Error("mesh catalogue: cannot move the extracted data to " + dir.string() + ": " +
                        ec.message());
    } catch (...) {
        fs::remove_all(tmp, ec);
        throw;
    }
    fs::remove_all(tmp, ec);
}

struct Catalogue {
    std::string dir;
    std::vector<CatalogueEntry> entries;
    std::map<std::string, size_t> mesh, points;  // name -> index into entries
};

// Opened catalogues, by folder (a test may point $PCB_CACHE_DIR elsewhere); extraction happens
// inside make(), once however many threads ask.
Memo<std::string, Catalogue>& opened_catalogues() {
    static Memo<std::string, Catalogue> opened(8);
    return opened;
}

Catalogue open_folder(const fs::path& dir) {
    std::error_code ec;
    if (!fs::exists(dir, ec)) extract(dir);
    Catalogue cat;
    cat.dir = dir.string();
    uintmax_t recorded_size = 0;
    const fs::path index = dir / "index.json";
    if (!read_index(index, cat.entries, recorded_size)) {
        // Written by another catalogue version (or removed): index the extracted files again.
        recorded_size = file_size_or_zero(cgal_data_archive());
        cat.entries = scan(dir);
        atomic_write_string(index.string(), index_text(cat.entries, recorded_size));
    }
    const uintmax_t size = file_size_or_zero(cgal_data_archive());
    if (size != 0 && recorded_size != 0 && size != recorded_size)
        throw Error("mesh catalogue: " + dir.string() + " was extracted from an archive of " +
                    std::to_string(recorded_size) + " bytes, but " + cgal_data_archive() + " has " +
                    std::to_string(size) + "; delete " + dir.string() + " to extract it again");
    for (size_t i = 0; i < cat.entries.size(); ++i) {
        const auto& e = cat.entries[i];
        (e.kind == CatalogueKind::mesh ? cat.mesh : cat.points)[e.name] = i;
    }
    return cat;
}

std::shared_ptr<const Catalogue> open_catalogue() {
    const fs::path dir = catalogue_folder();
    return opened_catalogues().get(dir.string(), [&] { return open_folder(dir); });
}

const CatalogueEntry& find_entry(const Catalogue& cat, const std::string& name,
                                 CatalogueKind kind) {
    const auto& names = kind == CatalogueKind::mesh ? cat.mesh : cat.points;
    if (auto it = names.find(name); it != names.end()) return cat.entries[it->second];
    const auto& other = kind == CatalogueKind::mesh ? cat.points : cat.mesh;
    std::string msg = std::string("mesh catalogue: unknown ") +
                      (kind == CatalogueKind::mesh ? "mesh" : "point set") + " '" + name + "'";
    if (other.count(name))
        msg += std::string(" ('") + name + "' is a " +
               (kind == CatalogueKind::mesh ? "point set" : "mesh") + ")";
    std::string known;
    for (const auto& kv : names)
        if (cat.entries[kv.second].readable()) known += (known.empty() ? "" : ", ") + kv.first;
    throw Error(msg + "; known: " + known);
}

// Loaded meshes and point sets by file path: the catalogue's files are a few MB each, and a
// sweep uses a handful.
Memo<std::string, Mesh>& loaded_meshes() {
    static Memo<std::string, Mesh> loaded(64);
    return loaded;
}
Memo<std::string, Cloud>& loaded_points() {
    static Memo<std::string, Cloud> loaded(64);
    return loaded;
}

}  // namespace

std::vector<std::string> catalogue_names() {
    std::vector<std::string> out;
    try {
        for (const auto& e : open_catalogue()->entries)
            if (e.kind == CatalogueKind::mesh && e.readable()) out.push_back(e.name);
    } catch (const std::exception&) {
        out.clear();  // no archive: loading a mesh raises the error naming the package
    }
    return out;
}

Constraint catalogue_mesh_name() {
    return one_of_lazy(catalogue_names, "one of the catalogue meshes (pcbench list datasets)");
}

std::vector<std::string> catalogue_mesh_list(const std::string& list, const std::string& who,
                                             bool allow_repeats) {
    std::vector<std::string> out;
    if (list.find_first_not_of(" \t") == std::string::npos) return out;
    const auto known = catalogue_names();
    for (size_t pos = 0;;) {
        const size_t comma = list.find(',', pos);
        const std::string entry =
            list.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos);
        const size_t a = entry.find_first_not_of(" \t"), b = entry.find_last_not_of(" \t");
        if (a == std::string::npos)
            throw ManifestError(who + ": empty name in \"" + list +
                                "\" (expected comma-separated catalogue mesh names)");
        const std::string name = entry.substr(a, b - a + 1);
        if (!allow_repeats && std::find(out.begin(), out.end(), name) != out.end())
            throw ManifestError(who + ": '" + name + "' is listed twice");
        if (!known.empty() && std::find(known.begin(), known.end(), name) == known.end()) {
            std::string names;
            for (const auto& k : known) names += (names.empty() ? "" : ", ") + k;
            throw ManifestError(who + ": unknown catalogue mesh '" + name + "'; known: " + names);
        }
        out.push_back(name);
        if (comma == std::string::npos) return out;
        pos = comma + 1;
    }
}

std::vector<CatalogueEntry> catalogue_entries() { return open_catalogue()->entries; }

std::string catalogue_dir() { return open_catalogue()->dir; }

std::string catalogue_mesh_path(const std::string& name) {
    const auto cat = open_catalogue();
    return (fs::path(cat->dir) / find_entry(*cat, name, CatalogueKind::mesh).file).string();
}

std::shared_ptr<const Mesh> catalogue_mesh(const std::string& name) {
    const std::string path = catalogue_mesh_path(name);
    return loaded_meshes().get(path, [&] { return read_mesh(path); });
}

std::string catalogue_points_path(const std::string& name) {
    const auto cat = open_catalogue();
    return (fs::path(cat->dir) / find_entry(*cat, name, CatalogueKind::points).file).string();
}

std::shared_ptr<const Cloud> catalogue_points(const std::string& name) {
    const std::string path = catalogue_points_path(name);
    return loaded_points().get(path, [&] { return read_points_file(path); });
}

}  // namespace pcb
