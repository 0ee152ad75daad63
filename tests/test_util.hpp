// Helpers shared by the end-to-end tests: temp folders, running the CLI, reading records.
#pragma once

#include <string>
#include <vector>

namespace pcb::test {

/// A fresh empty folder under the system temp dir, removed by the destructor.
struct TempDir {
    std::string path;
    TempDir();
    ~TempDir();
    std::string file(const std::string& name) const { return path + "/" + name; }
};

struct CommandResult {
    int status = -1;     // exit status, or 128 + signal
    std::string output;  // stdout and stderr together
};

/// Runs `args` (args[0] = program) and waits; output captured.
CommandResult run_command(const std::vector<std::string>& args);

/// Starts `args` in the background with output to `log_path`; returns the pid.
int spawn_command(const std::vector<std::string>& args, const std::string& log_path);

/// Names of the files under `dir` (not recursive), sorted.
std::vector<std::string> list_files(const std::string& dir);

void write_text(const std::string& path, const std::string& text);

}  // namespace pcb::test
