// Sweep progress on stderr: a live "done/total, failures, ETA" line on a terminal, one plain line
// per finished run otherwise (logs, CI).
#pragma once

#include <chrono>
#include <mutex>
#include <string>

#include "harness/manifest.hpp"

namespace pcb {

class Progress {
public:
    Progress(size_t total, size_t skipped, bool enabled);
    void report(const Run& run, bool ok, double seconds, const std::string& error);
    /// A run of the plan that another process sharing the folder holds: one fewer to wait for.
    void elsewhere();
    void finish();

private:
    std::string eta() const;
    std::mutex mutex_;
    size_t total_, done_ = 0, failed_ = 0;
    bool enabled_, tty_;
    std::chrono::steady_clock::time_point start_;
};

}  // namespace pcb
