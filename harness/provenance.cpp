#include "harness/provenance.hpp"

#include <CGAL/version.h>  // macros only; not the heavy CGAL headers
#include <unistd.h>

#include <chrono>
#include <ctime>

#include "harness/build_info.hpp"

namespace pcb {

std::string utc_now_iso() {
    const auto now = std::chrono::system_clock::now();
    const auto ms =
        std::chrono::duration_cast<std::chrono::milliseconds>(now.time_since_epoch()).count() %
        1000;
    const std::time_t t = std::chrono::system_clock::to_time_t(now);
    std::tm tm{};
    gmtime_r(&t, &tm);
    char buf[40];
    std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
    char out[48];
    std::snprintf(out, sizeof out, "%s.%03dZ", buf, static_cast<int>(ms));
    return out;
}

std::string host_name() {
    char buf[256] = {0};
    if (gethostname(buf, sizeof buf - 1) != 0) return "unknown";
    return buf;
}

ojson provenance(int threads, uint64_t seed, const std::string& start, const std::string& end) {
    const BuildInfo& b = build_info();
    ojson p;
    p["git_commit"] = b.git_commit;
    p["git_dirty"] = b.git_dirty;
    p["pcbench_version"] = b.version;
    p["compiler"] = b.compiler;
    p["pcl_version"] = b.pcl_version;
    p["open3d_version"] = b.open3d_version;
    p["cgal_version"] = CGAL_VERSION_STR;
    p["threads"] = threads;
    p["seed"] = seed;
    p["host"] = host_name();
    p["start"] = start;
    p["end"] = end;
    return p;
}

}  // namespace pcb
