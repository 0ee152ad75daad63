// libFuzzer target: the .pcd reader (core/io.hpp), with both non-finite policies.
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    pcb::fuzz::read_cloud_both_ways(data, size, "in.pcd");
    return 0;
}
