// libFuzzer target: the .ply reader (core/io.hpp), as a cloud with both non-finite policies and
// as a mesh.
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    pcb::fuzz::read_cloud_both_ways(data, size, "in.ply");
    const std::string path = pcb::fuzz::write_input(data, size, "mesh.ply");
    pcb::fuzz::expect_value_or_error([&] { pcb::read_mesh(path); });
    std::remove(path.c_str());
    return 0;
}
