// What this binary was built from; filled by cmake/build_info.cmake at build time.
#pragma once

namespace pcb {

struct BuildInfo {
    const char* git_commit;
    bool git_dirty;  // uncommitted changes to tracked files at build time
    const char* version;
    const char* compiler;
    const char* pcl_version;
    const char* open3d_version;
};

const BuildInfo& build_info();

}  // namespace pcb
