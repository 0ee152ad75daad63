// Every input the fuzzers found a defect with (fuzz/regressions/TARGET/, kept after the fix) is
// refused by the real reader with a pcb::Error naming the file, in the test binary's own build
// (scripts/fuzz runs them through the instrumented targets too).
#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include "core/error.hpp"
#include "core/io.hpp"
#include "datasets/loaders.hpp"
#include "harness/manifest.hpp"
#include "test_util.hpp"

namespace pcb {
namespace {

namespace fs = std::filesystem;

std::vector<fs::path> inputs(const std::string& target) {
    std::vector<fs::path> out;
    for (const auto& e :
         fs::directory_iterator(std::string(PCB_SOURCE_DIR) + "/fuzz/regressions/" + target))
        out.push_back(e.path());
    return out;
}

// Copies the input under a name with the reader's extension and expects a pcb::Error naming it.
template <class Read>
void expect_refused(const std::string& target, const std::string& ext, Read read) {
    const auto files = inputs(target);
    EXPECT_FALSE(files.empty()) << "no kept input for " << target;
    test::TempDir dir;
    for (const auto& f : files) {
        SCOPED_TRACE(f.string());
        const std::string path = dir.file("input" + ext);
        fs::copy_file(f, path, fs::copy_options::overwrite_existing);
        try {
            read(path);
            ADD_FAILURE() << "accepted";
        } catch (const Error& e) {
            EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
        }
    }
}

TEST(FuzzRegressions, EveryKeptInputIsRefusedWithAnError) {
    expect_refused("pcd", ".pcd", [](const std::string& p) { read_cloud(p); });
    expect_refused("off", ".off", [](const std::string& p) { read_mesh(p); });
    expect_refused("gt_log", ".log", [](const std::string& p) { read_gt_log(p); });
    expect_refused("manifest", ".json", [](const std::string& p) { load_plan(p); });
}

}  // namespace
}  // namespace pcb
