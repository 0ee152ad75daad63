// Faults of the results folder, on real mounts (CI runs as root; elsewhere these need root): a
// disk that fills up mid-sweep and a read-only folder. Each gives a clear message and a non-zero
// exit, loses nothing already stored (every record left is whole), and a rerun with space
// completes the sweep.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <string>

#include "test_util.hpp"

namespace pcb {
namespace {

namespace fs = std::filesystem;
using test::run_command;
using test::TempDir;

// A tmpfs of `size` mounted on a fresh folder for the test's lifetime.
struct Mount {
    std::string dir;
    bool ok = false;
    Mount(const std::string& where, const std::string& size) : dir(where) {
        fs::create_directories(dir);
        ok =
            run_command({"/bin/mount", "-t", "tmpfs", "-o", "size=" + size, "tmpfs", dir}).status ==
            0;
    }
    ~Mount() {
        if (ok) run_command({"/bin/umount", dir});
    }
};

const char* kManifest = R"({
  "name": "faults", "seed": 3,
  "dataset": {"generator": "mesh_sample", "params": {"points": 300, "gt_points": 300}},
  "stages": {"f": [{"method": "random_sample", "grid": {"points": [10, 20, 30, 40, 50, 60, 70, 80,
                    90, 100, 110, 120, 130, 140, 150, 160, 170, 180, 190, 200]}}]},
  "metrics": ["points_out", "chamfer_l1_avg", "hausdorff"]
})";

// Every record file under DIR/runs parses as JSON (no half-written record).
size_t whole_records(const std::string& out) {
    size_t n = 0;
    for (const auto& e : fs::directory_iterator(out + "/runs")) {
        if (e.path().extension() != ".json") continue;
        std::ifstream in(e.path());
        const std::string text((std::istreambuf_iterator<char>(in)), {});
        EXPECT_FALSE(nlohmann::json::parse(text, nullptr, false).is_discarded()) << e.path();
        ++n;
    }
    return n;
}

TEST(Faults, DiskFullMidSweepLosesNothingAndARerunCompletes) {
    if (geteuid() != 0) GTEST_SKIP() << "mounting a tmpfs needs root (CI runs as root)";
    TempDir dir;
    const std::string manifest = dir.file("m.json");
    test::write_text(manifest, kManifest);
    Mount small(dir.file("small"), "48k");  // the manifest copy and a few records fit
    ASSERT_TRUE(small.ok) << "cannot mount a tmpfs on " << small.dir;
    const std::string out = small.dir + "/out";
    const auto r = run_command({PCB_CLI, "run", manifest, "--out", out, "-q"});
    EXPECT_NE(r.status, 0);
    EXPECT_NE(r.err.find("computed but not stored"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("disk full"), std::string::npos) << r.err;
    const size_t kept = whole_records(out);
    EXPECT_LT(kept, 20u) << r.err;
    // Move the folder to a disk with space: the rerun keeps what was stored and completes.
    fs::create_directories(dir.file("big"));
    const auto copy = run_command({"/bin/cp", "-a", out, dir.file("big/out")});
    ASSERT_EQ(copy.status, 0) << copy.err;
    const auto again = run_command({PCB_CLI, "run", manifest, "--out", dir.file("big/out")});
    EXPECT_EQ(again.status, 0) << again.err;
    EXPECT_NE(again.err.find(std::to_string(kept) + " already ok"), std::string::npos) << again.err;
    EXPECT_EQ(whole_records(dir.file("big/out")), 20u);
}

TEST(Faults, ReadOnlyFolderIsAClearErrorAndChangesNothing) {
    if (geteuid() != 0) GTEST_SKIP() << "mounting a tmpfs needs root (CI runs as root)";
    TempDir dir;
    const std::string manifest = dir.file("m.json");
    test::write_text(manifest, kManifest);
    Mount ro(dir.file("ro"), "1m");
    ASSERT_TRUE(ro.ok) << "cannot mount a tmpfs on " << ro.dir;
    const std::string out = ro.dir + "/out";
    ASSERT_EQ(run_command({PCB_CLI, "run", manifest, "--out", out, "-q"}).status, 0);
    ASSERT_EQ(run_command({"/bin/mount", "-o", "remount,ro", ro.dir}).status, 0);
    const auto r = run_command({PCB_CLI, "run", manifest, "--out", out, "--no-resume", "-q"});
    EXPECT_NE(r.status, 0);
    EXPECT_NE(r.err.find(out), std::string::npos) << r.err;  // names the folder
    EXPECT_NE(r.err.find("Read-only file system"), std::string::npos) << r.err;
    EXPECT_EQ(whole_records(out), 20u);  // nothing lost
}

}  // namespace
}  // namespace pcb
