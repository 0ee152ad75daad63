// libFuzzer target: the pose readers: 4x4 matrix files (core/pose_io.hpp, pcbench eval) and
// poses files of 12 or 16 numbers a line, optionally named (datasets/loaders.hpp: KITTI poses,
// cloud_folder) and the KITTI calib.txt Tr line.
#include "core/pose_io.hpp"
#include "datasets/loaders.hpp"
#include "fuzz_util.hpp"

using namespace pcb;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::string path = fuzz::write_input(data, size, "poses.txt");
    fuzz::expect_value_or_error([&] { read_pose_matrix(path); });
    fuzz::expect_value_or_error([&] { read_poses_file(path); });
    fuzz::expect_value_or_error([&] { read_kitti_calib_tr(path); });
    std::remove(path.c_str());
    return 0;
}
