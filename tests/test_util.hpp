// Helpers shared by the tests: temp folders (plain and per-test fixture), running commands,
// listing and writing files.
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "harness/record.hpp"

namespace pcb::test {

/// `<repository>/tests/data/<relative>`: the tests' data lives under the repository only (a
/// test checks that no tracked file reads anything beside it). Throws std::runtime_error naming
/// the path when the file is missing, so a test fails rather than skips.
inline std::string test_data(const std::string& relative) {
    const std::string path = std::string(PCB_TEST_DATA_DIR) + "/" + relative;
    if (!std::filesystem::exists(path)) throw std::runtime_error("test data file missing: " + path);
    return path;
}

/// The interpreter and folder of the external-method test scripts (tests/data/external/).
inline std::string py_prefix() { return "/usr/bin/python3 " + test_data("external") + "/"; }

/// `/usr/bin/python3 <repository>/tests/data/external/<script>`.
inline std::string py(const std::string& script) { return py_prefix() + script; }

/// A run record's JSON form without what may differ between two executions of the same run
/// (provenance, timings, time_s metrics, the worker's resident memory).
nlohmann::ordered_json comparable(const RunRecord& r);

/// 4 lidar_street scans paired with their neighbours (3 pairs; scans 1 and 2 are in two pairs
/// each: 4 distinct views in 6 view slots), the slow counting filter test_slow_jitter
/// (test_stage_cache.cpp), a voxel grid, two detectors swept over two keypoint counts: 12 runs
/// whose stage outputs are shared between runs and between pairs (stage cache, worker tests).
inline const char* kSharedViewsManifest = R"({"name": "shared_views", "seed": 9,
  "dataset": {"generator": "lidar_street", "params": {"scans": 4, "spacing_m": 3.0},
              "pairs": {"gap": 1}},
  "stages": {
    "jitter": [{"method": "test_slow_jitter"}],
    "voxel": [{"method": "voxel_grid", "params": {"leaf_m": 0.4}}],
    "detector": [{"method": "random"}, {"method": "uniform", "params": {"leaf_m": 2.0}}]
  },
  "sweep": {"detector.keypoints": [32, 64]},
  "metrics": ["repeatability", "points_out", "time_s"]})";

/// A fresh empty folder under the system temp dir, removed by the destructor.
struct TempDir {
    std::string path;
    TempDir();
    ~TempDir();
    std::string file(const std::string& name) const { return path + "/" + name; }
};

/// Each test gets its own folder (pid + test suite + test name), removed afterwards.
class TempDirTest : public ::testing::Test {
protected:
    void SetUp() override;
    void TearDown() override;

    std::string path(const std::string& name) const { return (dir_ / name).string(); }
    /// Writes `bytes` (binary) to path(name) and returns that path.
    std::string write_file(const std::string& name, const std::string& bytes) const;
    static std::string read_bytes(const std::string& path);

    std::filesystem::path dir_;
};

struct CommandResult {
    int status = -1;     // exit status, or 128 + signal
    std::string out;     // stdout
    std::string err;     // stderr
    std::string output;  // both: out followed by err
};

/// Runs `args` (args[0] = program, no shell) and waits; stdout and stderr captured separately.
/// Throws std::runtime_error when the program cannot be started.
CommandResult run_command(const std::vector<std::string>& args);

/// Starts `args` in the background with output to `log_path`; returns the pid.
int spawn_command(const std::vector<std::string>& args, const std::string& log_path);

/// Names of the files under `dir` (not recursive), sorted.
std::vector<std::string> list_files(const std::string& dir);

/// Writes `text` to `path` as is (binary).
void write_text(const std::string& path, const std::string& text);

}  // namespace pcb::test
