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

std::vector<std::string> tracked_files() {
    const CommandResult r = run_command({"git", "-C", PCB_SOURCE_DIR, "ls-files", "-z"});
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
        std::ifstream in(path, std::ios::binary);
        std::ostringstream text;
        text << in.rdbuf();
        if (text.str().find(planning) != std::string::npos) offenders.push_back(f);
    }
    EXPECT_TRUE(offenders.empty()) << "these tracked files name " << planning << ": "
                                   << ::testing::PrintToString(offenders);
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

}  // namespace
}  // namespace pcb::test
