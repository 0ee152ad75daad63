#include "harness/progress.hpp"

#include <unistd.h>

#include <cstdio>

namespace pcb {

Progress::Progress(size_t total, size_t skipped, bool enabled)
    : total_(total),
      enabled_(enabled),
      tty_(isatty(STDERR_FILENO) == 1),
      start_(std::chrono::steady_clock::now()) {
    if (enabled_)
        std::fprintf(stderr, "pcbench: %zu runs to do, %zu already stored as ok\n", total, skipped);
}

std::string Progress::eta() const {
    if (done_ == 0) return "--:--";
    const double elapsed =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    const auto left = static_cast<long>(elapsed / static_cast<double>(done_) *
                                        static_cast<double>(total_ - done_));
    char buf[32];
    std::snprintf(buf, sizeof buf, "%02ld:%02ld:%02ld", left / 3600, left / 60 % 60, left % 60);
    return buf;
}

void Progress::report(const Run& run, bool ok, double seconds, const std::string& error) {
    if (!enabled_) return;
    std::lock_guard<std::mutex> lock(mutex_);
    ++done_;
    if (!ok) ++failed_;
    std::string what;
    for (const auto& s : run.stages) what += (what.empty() ? "" : " | ") + s.label;
    if (tty_) {
        if (!ok) std::fprintf(stderr, "\r\033[Kfailed %s: %s\n", run.run_id.c_str(), error.c_str());
        std::fprintf(stderr, "\r\033[K[%zu/%zu] %zu failed, ETA %s  %s", done_, total_, failed_,
                     eta().c_str(), what.c_str());
    } else {
        std::fprintf(stderr, "[%zu/%zu] %s %s %s | %s (%.3f s)%s%s\n", done_, total_,
                     ok ? "ok" : "FAILED", run.run_id.c_str(),
                     run.axes.value("dataset", "").c_str(), what.c_str(), seconds, ok ? "" : ": ",
                     error.c_str());
    }
    std::fflush(stderr);
}

void Progress::elsewhere() {
    std::lock_guard<std::mutex> lock(mutex_);
    if (total_ > 0) --total_;
}

void Progress::finish() {
    if (!enabled_) return;
    if (tty_ && total_ > 0) std::fprintf(stderr, "\n");
    std::fprintf(stderr, "pcbench: %zu done, %zu failed\n", done_, failed_);
}

}  // namespace pcb
