// The repository stands alone: no tracked file reads or cites the planning folder that CI lays
// beside the clone, and the tests' data lives under the repository.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "test_util.hpp"

namespace pcb::test {
namespace {

namespace fs = std::filesystem;

std::string file_text(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    std::ostringstream text;
    text << in.rdbuf();
    return text.str();
}

std::vector<std::string> tracked_files() {
    const CommandResult r = run_command({"/usr/bin/git", "-C", PCB_SOURCE_DIR, "ls-files", "-z"});
    EXPECT_EQ(r.status, 0) << "git ls-files failed: " << r.err;
    std::vector<std::string> files;
    for (size_t pos = 0; pos < r.out.size();) {
        const size_t end = r.out.find('\0', pos);
        files.push_back(r.out.substr(pos, end - pos));
        if (end == std::string::npos) break;
        pos = end + 1;
    }
    return files;
}

TEST(Repository, NoTrackedFileNamesThePlanningFolder) {
    // Spelled in two pieces so that this file does not name it itself.
    const std::string planning = std::string("..") + "/shared";
    const auto files = tracked_files();
    ASSERT_GT(files.size(), 100u) << "expected the repository's files from git ls-files";
    std::vector<std::string> offenders;
    for (const auto& f : files) {
        const std::string path = std::string(PCB_SOURCE_DIR) + "/" + f;
        if (!fs::is_regular_file(path)) continue;
        if (file_text(path).find(planning) != std::string::npos) offenders.push_back(f);
    }
    EXPECT_TRUE(offenders.empty())
        << "these tracked files name " << planning << ": " << ::testing::PrintToString(offenders);
}

TEST(Repository, TestDataLivesUnderTheRepository) {
    const fs::path root = fs::weakly_canonical(PCB_SOURCE_DIR);
    const fs::path data = fs::weakly_canonical(PCB_TEST_DATA_DIR);
    EXPECT_EQ(data, root / "tests" / "data");
    for (const char* f : {"peers/README.md", "peers/pugan_fandisk.off", "real/README.md",
                          "real/bun0.pcd", "real/kinect_frame0.pcd", "external/cloudio.py"}) {
        const fs::path p = fs::weakly_canonical(test_data(f));
        EXPECT_EQ(p.string().rfind(root.string() + "/", 0), 0u) << p;
    }
}

// docs/catalogue.md is `pcbench list --format md`: a method, metric or parameter doc changed
// without regenerating it fails here.
TEST(Repository, CommittedCatalogueIsTheRegistrysListing) {
    const CommandResult r = run_command({PCB_CLI, "list", "--format", "md"});
    ASSERT_EQ(r.status, 0) << r.err;
    const std::string committed = file_text(std::string(PCB_SOURCE_DIR) + "/docs/catalogue.md");
    EXPECT_GT(r.out.size(), 10000u);
    EXPECT_TRUE(committed == r.out) << "docs/catalogue.md is stale: regenerate it with "
                                       "build/pcbench list --format md > docs/catalogue.md";
}

bool empty_folder(const std::string& dir) { return fs::is_empty(dir); }

// Registration does no I/O: with a fresh cache folder, `pcbench --help`, `pcbench list methods`,
// `pcbench list --format md` and the test binary's own start-up (listing its tests runs every
// registrar and no test) leave the folder empty: none of them extracts the mesh catalogue.
TEST(Repository, RegistrationReadsNothing) {
    TempDir cache;
    const std::string env = "PCB_CACHE_DIR=" + cache.path;
    for (const std::vector<std::string>& args :
         {std::vector<std::string>{"/usr/bin/env", env, PCB_CLI, "--help"},
          {"/usr/bin/env", env, PCB_CLI, "list", "methods"},
          {"/usr/bin/env", env, PCB_CLI, "list", "--format", "md"},
          {"/usr/bin/env", env, fs::read_symlink("/proc/self/exe").string(),
           "--gtest_list_tests"}}) {
        const CommandResult r = run_command(args);
        EXPECT_EQ(r.status, 0) << args[2] << " " << args[3] << ": " << r.err;
        EXPECT_TRUE(empty_folder(cache.path))
            << args[2] << " " << args[3] << " wrote into " << cache.path;
    }
    // The catalogue is extracted on first use, e.g. by `pcbench list datasets` (a control: the
    // folder is the one the catalogue uses).
    EXPECT_EQ(run_command({"/usr/bin/env", env, PCB_CLI, "list", "datasets"}).status, 0);
    EXPECT_TRUE(fs::exists(cache.path + "/cgal-data/index.json"));
}

}  // namespace
}  // namespace pcb::test
