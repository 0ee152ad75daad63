// libFuzzer target: the 3DMatch / Redwood gt.log reader (datasets/loaders.hpp).
#include "datasets/loaders.hpp"
#include "fuzz_util.hpp"

using namespace pcb;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::string path = fuzz::write_input(data, size, "gt.log");
    fuzz::expect_value_or_error([&] { read_gt_log(path); });
    std::remove(path.c_str());
    return 0;
}
