// Mesh catalogue (extraction of Debian's libcgal-demo archive, its index, names, point sets) and
// the mesh_sample generator.
#include <gtest/gtest.h>
#include <stdlib.h>
#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "core/error.hpp"
#include "core/fs.hpp"
#include "core/io.hpp"
#include "core/registry.hpp"
#include "datasets/catalogue.hpp"
#include "test_util.hpp"

namespace pcb {
namespace {

namespace fs = std::filesystem;

// Sets an environment variable for the scope of one test.
struct ScopedEnv {
    std::string name, old;
    bool had;
    ScopedEnv(const std::string& n, const std::string& value) : name(n) {
        const char* v = std::getenv(n.c_str());
        had = v != nullptr;
        if (had) old = v;
        setenv(n.c_str(), value.c_str(), 1);
    }
    ~ScopedEnv() { had ? setenv(name.c_str(), old.c_str(), 1) : unsetenv(name.c_str()); }
};

const CatalogueEntry* find(const std::vector<CatalogueEntry>& entries, const std::string& name,
                           CatalogueKind kind) {
    for (const auto& e : entries)
        if (e.name == name && e.kind == kind) return &e;
    return nullptr;
}

TEST(Datasets, CatalogueExtractsIntoAFreshCache) {
    test::TempDir cache;
    ScopedEnv env("PCB_CACHE_DIR", cache.path);
    const std::string path = catalogue_mesh_path("fandisk");
    EXPECT_EQ(path, cache.path + "/cgal-data/meshes/fandisk.off");
    EXPECT_EQ(catalogue_dir(), cache.path + "/cgal-data");
    EXPECT_TRUE(fs::exists(cache.path + "/cgal-data/index.json"));
    const auto mesh = catalogue_mesh("bunny00");
    EXPECT_EQ(mesh->vertices.size(), 37706u);  // the counts in the OFF header of bunny00.off
    EXPECT_EQ(mesh->triangles.size(), 75408u);
    EXPECT_GT(mesh->area(), 0.0);
    // The whole of data/meshes and data/points_3, nothing left of the private extraction folder.
    EXPECT_EQ(test::list_files(cache.path), std::vector<std::string>{"cgal-data"});
    EXPECT_EQ(test::list_files(cache.path + "/cgal-data/meshes").size(), 143u);
    EXPECT_EQ(test::list_files(cache.path + "/cgal-data/points_3").size(), 31u);
}

// Vertex and triangle counts of an OFF file: "OFF", then "V F E", V vertex lines, F face lines
// "n i1 ... in"; '#' starts a comment.
std::pair<size_t, size_t> off_counts(const std::string& path) {
    std::ifstream in(path);
    std::vector<std::string> lines;
    for (std::string line; std::getline(in, line);) {
        line = line.substr(0, line.find('#'));
        if (line.find_first_not_of(" \t\r") != std::string::npos) lines.push_back(line);
    }
    size_t next = 1;  // counts on the "OFF" line itself, or on the next one
    const bool inline_counts = lines.at(0).find_first_of("0123456789") != std::string::npos;
    std::istringstream header(inline_counts ? lines[0].substr(lines[0].find("OFF") + 3)
                                            : lines.at(next++));
    size_t v = 0, f = 0;
    header >> v >> f;
    const size_t first_vertex = next;
    size_t triangles = 0;
    for (size_t k = 0; k < f; ++k) {
        std::istringstream face(lines.at(first_vertex + v + k));
        size_t corners = 0;
        face >> corners;
        triangles += corners - 2;
    }
    return {v, triangles};
}

TEST(Datasets, CatalogueIndexListsEveryMeshAndPointSet) {
    const auto entries = catalogue_entries();
    size_t meshes = 0, points = 0;
    for (const auto& e : entries) (e.kind == CatalogueKind::mesh ? meshes : points)++;
    EXPECT_EQ(meshes, 143u);
    EXPECT_EQ(points, 31u);
    // Counts agree with the files themselves, counted here without our readers: an OFF file's
    // vertex count and its faces fan-triangulated (a face of n corners gives n - 2 triangles).
    for (const char* name : {"bunny00", "blade", "turbine", "cube_quad"}) {
        SCOPED_TRACE(name);
        const CatalogueEntry* e = find(entries, name, CatalogueKind::mesh);
        ASSERT_NE(e, nullptr);
        ASSERT_TRUE(e->readable()) << e->error;
        ASSERT_EQ(fs::path(e->file).extension(), ".off");
        const auto [vertices, triangles] = off_counts(catalogue_dir() + "/" + e->file);
        EXPECT_EQ(e->vertices, vertices);
        EXPECT_EQ(e->faces, triangles);
    }
    const CatalogueEntry* cube_quad = find(entries, "cube_quad", CatalogueKind::mesh);
    EXPECT_EQ(cube_quad->faces, 12u);  // 6 quads, fan-triangulated
    const CatalogueEntry* kitten = find(entries, "kitten", CatalogueKind::points);
    ASSERT_NE(kitten, nullptr);
    EXPECT_EQ(kitten->file, "points_3/kitten.xyz");
    EXPECT_EQ(kitten->vertices, 5210u);
    EXPECT_EQ(kitten->faces, 0u);
    EXPECT_TRUE(kitten->normals);
    // Files our readers cannot read carry the reader's error instead of counts.
    const CatalogueEntry* stl = find(entries, "pig.stl", CatalogueKind::mesh);
    ASSERT_NE(stl, nullptr);
    EXPECT_FALSE(stl->readable());
    EXPECT_EQ(stl->error.rfind("meshes/pig.stl: unsupported mesh file extension", 0), 0u)
        << stl->error;  // names the file relative to the catalogue folder
    EXPECT_EQ(stl->vertices, 0u);
    // The index file holds the same.
    const auto index = nlohmann::json::parse(read_file(catalogue_dir() + "/index.json"));
    ASSERT_EQ(index["entries"].size(), entries.size());
    for (const auto& j : index["entries"]) {
        const CatalogueEntry* e = find(
            entries, j["name"], j["kind"] == "mesh" ? CatalogueKind::mesh : CatalogueKind::points);
        ASSERT_NE(e, nullptr) << j.dump();
        EXPECT_EQ(j["file"], e->file);
        if (e->readable()) {
            EXPECT_EQ(j["vertices"], e->vertices);
        } else {
            EXPECT_EQ(j["error"], e->error);
        }
    }
}

TEST(Datasets, CatalogueNamesKeepTheExtensionOnlyForRepeatedStems) {
    const auto entries = catalogue_entries();
    auto file_of = [&](const std::string& name, CatalogueKind kind) {
        const CatalogueEntry* e = find(entries, name, kind);
        return e ? e->file : std::string("(none)");
    };
    const auto M = CatalogueKind::mesh, P = CatalogueKind::points;
    EXPECT_EQ(file_of("sphere", M), "meshes/sphere.off");
    EXPECT_EQ(file_of("sphere.ply", M), "meshes/sphere.ply");
    EXPECT_EQ(file_of("sphere.stl", M), "meshes/sphere.stl");
    EXPECT_EQ(file_of("pig", M), "meshes/pig.off");
    EXPECT_EQ(file_of("b9", M), "meshes/b9.ply");  // b9.ply and b9_mesh.off: different stems
    EXPECT_EQ(file_of("b9_mesh", M), "meshes/b9_mesh.off");
    EXPECT_EQ(file_of("kitten.off", P), "points_3/kitten.off");
    EXPECT_EQ(file_of("oni", P), "points_3/oni.ply");
    EXPECT_EQ(file_of("oni.pwn", P), "points_3/oni.pwn");
    EXPECT_EQ(file_of("cube", P), "points_3/cube.xyz");
    EXPECT_EQ(file_of("cube.pwn", P), "points_3/cube.pwn");
    EXPECT_EQ(file_of("blobby", M), "meshes/blobby.off");  // kinds have their own names
    EXPECT_EQ(file_of("blobby", P), "points_3/blobby.xyz");
    // Names are unique within a kind; catalogue_names() = the readable meshes.
    std::set<std::pair<int, std::string>> seen;
    for (const auto& e : entries) EXPECT_TRUE(seen.insert({int(e.kind), e.name}).second) << e.name;
    const auto& names = catalogue_names();
    EXPECT_TRUE(std::is_sorted(names.begin(), names.end()));
    size_t readable_meshes = 0;
    for (const auto& e : entries) {
        if (e.kind != M) continue;
        readable_meshes += e.readable();
        EXPECT_EQ(std::count(names.begin(), names.end(), e.name), e.readable() ? 1 : 0) << e.name;
    }
    EXPECT_EQ(names.size(), readable_meshes);
}

TEST(Datasets, CataloguePointSets) {
    const auto kitten = catalogue_points("kitten");
    EXPECT_EQ(kitten->size(), 5210u);
    EXPECT_TRUE(kitten->has_normals());
    const auto pwn = catalogue_points("oni.pwn");  // CGAL's points-with-normals text
    EXPECT_EQ(pwn->size(), 1435u);
    EXPECT_TRUE(pwn->has_normals());
    EXPECT_EQ(catalogue_points("building")->size(), 100000u);
    EXPECT_EQ(catalogue_points_path("cube"), catalogue_dir() + "/points_3/cube.xyz");
    try {
        catalogue_points("bunny00");
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("is a mesh"), std::string::npos) << e.what();
    }
    EXPECT_THROW(catalogue_mesh("kitten"), Error);   // a point set, not a mesh
    EXPECT_THROW(catalogue_mesh("pig.stl"), Error);  // listed, but unreadable
}

TEST(Datasets, MissingPackageIsNamed) {
    test::TempDir cache;
    ScopedEnv env("PCB_CACHE_DIR", cache.path);
    ScopedEnv data("PCB_CGAL_DATA", cache.path + "/absent.tar.gz");
    for (auto call : {+[] { catalogue_mesh_path("cow"); }, +[] { catalogue_entries(); },
                      +[] { catalogue_points("kitten"); }}) {
        try {
            call();
            FAIL() << "no error";
        } catch (const Error& e) {
            EXPECT_NE(std::string(e.what()).find("libcgal-demo"), std::string::npos) << e.what();
        }
    }
    EXPECT_THROW(catalogue_mesh_path("no_such_mesh"), Error);
    EXPECT_EQ(test::list_files(cache.path), std::vector<std::string>{});
}

TEST(Datasets, UnknownNamesListTheKnownOnes) {
    try {
        catalogue_mesh_path("no_such_mesh");
        FAIL() << "no error";
    } catch (const Error& e) {
        const std::string what = e.what();
        EXPECT_NE(what.find("unknown mesh 'no_such_mesh'"), std::string::npos) << what;
        EXPECT_NE(what.find("bunny00"), std::string::npos) << what;
    }
}

// A catalogue folder made by hand: the index is what is read (nothing is extracted again), an
// index of another version is rebuilt from the files, and an archive of another size is refused.
TEST(Datasets, CatalogueIndexIsReusedRebuiltAndChecked) {
    test::TempDir cache;
    ScopedEnv env("PCB_CACHE_DIR", cache.path);
    const std::string dir = cache.path + "/cgal-data";
    fs::create_directories(dir + "/meshes");
    fs::create_directories(dir + "/points_3");
    test::write_text(dir + "/meshes/tri.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
    test::write_text(dir + "/points_3/two.xyz", "0 0 0\n1 1 1\n");
    const auto archive_size = fs::file_size(cgal_data_archive());
    auto write_index = [&](int version, uintmax_t size, const std::string& vertices) {
        test::write_text(dir + "/index.json",
                         "{\"version\": " + std::to_string(version) + ", \"archive\": \"x\", " +
                             "\"archive_size\": " + std::to_string(size) +
                             ", \"entries\": [{\"name\": \"tri\", \"kind\": \"mesh\", \"file\": " +
                             "\"meshes/tri.off\", \"vertices\": " + vertices + ", \"faces\": 1}]}");
    };
    {  // Reused as is: the index says 99 vertices, and that is what is listed.
        write_index(2, archive_size, "99");
        const auto entries = catalogue_entries();
        ASSERT_EQ(entries.size(), 1u);
        EXPECT_EQ(entries[0].vertices, 99u);
    }
    const std::string other = cache.path + "/other";  // a second cache folder, fresh in-process
    {
        ScopedEnv env2("PCB_CACHE_DIR", other);
        fs::create_directories(other);
        fs::rename(dir, other + "/cgal-data");
        const std::string dir2 = other + "/cgal-data";
        test::write_text(dir2 + "/index.json", "{\"version\": 0, \"entries\": []}");
        const auto entries = catalogue_entries();  // rebuilt from the two files
        ASSERT_EQ(entries.size(), 2u);
        EXPECT_EQ(entries[0].name, "tri");
        EXPECT_EQ(entries[0].vertices, 3u);
        EXPECT_EQ(entries[0].faces, 1u);
        EXPECT_EQ(entries[1].name, "two");
        EXPECT_EQ(entries[1].kind, CatalogueKind::points);
        EXPECT_EQ(entries[1].vertices, 2u);
        const auto rebuilt = nlohmann::json::parse(read_file(dir2 + "/index.json"));
        EXPECT_EQ(rebuilt["version"], 2);
        EXPECT_EQ(rebuilt["entries"].size(), 2u);
    }
    const std::string third = cache.path + "/third";
    {
        ScopedEnv env3("PCB_CACHE_DIR", third);
        fs::create_directories(third);
        fs::rename(other + "/cgal-data", third + "/cgal-data");
        const std::string dir3 = third + "/cgal-data";
        test::write_text(dir3 + "/index.json",
                         "{\"version\": 2, \"archive\": \"x\", \"archive_size\": 12, "
                         "\"entries\": []}");
        try {
            catalogue_entries();
            FAIL() << "no error";
        } catch (const Error& e) {
            EXPECT_NE(std::string(e.what()).find("delete " + dir3), std::string::npos) << e.what();
        }
    }
}

// Two processes extracting into the same fresh cache at once: both list the same catalogue and
// exactly one extraction survives.
TEST(Datasets, ConcurrentProcessesShareOneExtraction) {
    test::TempDir cache, logs;
    ScopedEnv env("PCB_CACHE_DIR", cache.path);
    const int a = test::spawn_command({PCB_CLI, "list", "datasets"}, logs.file("a"));
    const int b = test::spawn_command({PCB_CLI, "list", "datasets"}, logs.file("b"));
    for (int pid : {a, b}) {
        int st = 0;
        ASSERT_EQ(waitpid(pid, &st, 0), pid);
        EXPECT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0);
    }
    std::ifstream fa(logs.file("a")), fb(logs.file("b"));
    const std::string oa((std::istreambuf_iterator<char>(fa)), {}),
        ob((std::istreambuf_iterator<char>(fb)), {});
    EXPECT_EQ(oa, ob);
    EXPECT_NE(oa.find("CATALOGUE: 143 meshes and 31 point sets"), std::string::npos) << oa;
    EXPECT_NE(oa.find("bunny00"), std::string::npos);
    EXPECT_EQ(test::list_files(cache.path), std::vector<std::string>{"cgal-data"});
    // Threads of one process share one extraction too.
    test::TempDir cache2;
    ScopedEnv env2("PCB_CACHE_DIR", cache2.path);
    std::vector<size_t> counts(4);
    std::vector<std::thread> pool;
    for (size_t t = 0; t < counts.size(); ++t)
        pool.emplace_back([&, t] { counts[t] = catalogue_entries().size(); });
    for (auto& th : pool) th.join();
    for (size_t c : counts) EXPECT_EQ(c, 174u);
    EXPECT_EQ(test::list_files(cache2.path), std::vector<std::string>{"cgal-data"});
}

TEST(Datasets, MeshSampleIsSeededNoisyAndNormalised) {
    const DatasetInfo* info = Registry::get().dataset("mesh_sample");
    ASSERT_NE(info, nullptr);
    const Params clean = resolve_params(
        info->params,
        json{{"mesh", "sphere"}, {"points", 5000}, {"gt_points", 3000}, {"normalize", true}}, "t");
    const Params noisy = resolve_params(
        info->params,
        json{{"mesh", "sphere"}, {"points", 5000}, {"noise_sigma", 0.01}, {"normalize", true}},
        "t");
    const DatasetItem a = info->make(clean, "sphere", 4);
    EXPECT_EQ(a.id, "sphere");
    ASSERT_EQ(a.input.size(), 5000u);
    ASSERT_EQ(a.gt.size(), 3000u);
    ASSERT_TRUE(a.mesh);
    // Normalised: every vertex within the unit sphere, at least one on it.
    double max_r = 0;
    for (const auto& v : a.mesh->vertices) max_r = std::max(max_r, v.cast<double>().norm());
    EXPECT_NEAR(max_r, 1.0, 0.05);
    // The same seed gives the same clean input; the noisy one departs by sigma per axis.
    const DatasetItem b = info->make(noisy, "sphere", 4);
    ASSERT_EQ(b.input.size(), a.input.size());
    double ss = 0;
    for (size_t i = 0; i < a.input.size(); ++i)
        ss += (b.input.points[i] - a.input.points[i]).cast<double>().squaredNorm();
    EXPECT_NEAR(std::sqrt(ss / (3.0 * a.input.size())), 0.01, 0.0005);
}

}  // namespace
}  // namespace pcb
