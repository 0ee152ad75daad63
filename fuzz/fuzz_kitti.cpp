// libFuzzer target: the .bin reader (core/io.hpp).
#include "core/io.hpp"
#include "fuzz_util.hpp"

using namespace pcb;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::string path = fuzz::write_input(data, size, "in.bin");
    {
        ReadOptions drop;
        drop.non_finite = NonFinitePolicy::drop;
        fuzz::expect_value_or_error([&] { read_cloud(path); });
        fuzz::expect_value_or_error([&] { read_cloud(path, drop); });
    }
    std::remove(path.c_str());
    return 0;
}
