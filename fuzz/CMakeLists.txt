# libFuzzer targets for every reader of pcbench and its manifest parser (scripts/fuzz builds and
# runs them). A project of its own, configured with clang++: each target is instrumented with
# -fsanitize=fuzzer,address,undefined and links only the sources it needs (the readers: core I/O
# and the loaders' text parsers, PCL's io for PCD; the manifest: the harness's parser, the
# parameter schema and the registry, with fake methods registered by the target itself).
cmake_minimum_required(VERSION 3.22)
project(pcbench_fuzz LANGUAGES C CXX)  # C: for FindMPI (Debian's VTK names MPI::MPI_C)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "configure with clang++ (libFuzzer): cmake -S fuzz -B build-fuzz "
                      "-DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang")
endif()
find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

get_filename_component(PCB_ROOT ${CMAKE_CURRENT_SOURCE_DIR}/.. ABSOLUTE)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(MPI QUIET COMPONENTS C)
find_package(PCL 1.13 REQUIRED COMPONENTS common io)

set(PCB_FUZZ_FLAGS -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined
                   -fno-omit-frame-pointer -g -O1)

# The readers: every cloud, mesh and pose format, and the loaders' text formats.
add_library(pcb_fuzz_readers STATIC
  ${PCB_ROOT}/core/io.cpp ${PCB_ROOT}/core/io_ply.cpp ${PCB_ROOT}/core/io_ply_header.cpp
  ${PCB_ROOT}/core/io_ply_write.cpp ${PCB_ROOT}/core/io_xyz.cpp ${PCB_ROOT}/core/io_mesh.cpp
  ${PCB_ROOT}/core/io_kitti.cpp ${PCB_ROOT}/core/io_pcd.cpp ${PCB_ROOT}/core/types.cpp
  ${PCB_ROOT}/core/fs.cpp ${PCB_ROOT}/core/pose_io.cpp ${PCB_ROOT}/core/hash.cpp
  ${PCB_ROOT}/core/params.cpp ${PCB_ROOT}/datasets/loaders.cpp)
target_include_directories(pcb_fuzz_readers PUBLIC ${PCB_ROOT})
target_include_directories(pcb_fuzz_readers SYSTEM PUBLIC ${PCL_INCLUDE_DIRS})
target_compile_definitions(pcb_fuzz_readers PUBLIC ${PCL_DEFINITIONS})
target_compile_options(pcb_fuzz_readers PUBLIC -fsanitize=fuzzer-no-link,address,undefined
                       -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g -O1)
target_link_libraries(pcb_fuzz_readers PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json
                      ${PCL_LIBRARIES})

# The manifest parser: no adapter, no dataset, no metric of the project (fakes in the target).
add_library(pcb_fuzz_manifest STATIC
  ${PCB_ROOT}/harness/manifest.cpp ${PCB_ROOT}/harness/expand.cpp
  ${PCB_ROOT}/harness/manifest_util.cpp ${PCB_ROOT}/harness/specs.cpp
  ${PCB_ROOT}/harness/identity.cpp ${PCB_ROOT}/harness/labels.cpp
  ${PCB_ROOT}/harness/content_files.cpp ${PCB_ROOT}/harness/report_claims.cpp
  ${PCB_ROOT}/harness/tables.cpp ${PCB_ROOT}/harness/record.cpp ${PCB_ROOT}/harness/collect.cpp
  ${PCB_ROOT}/core/params.cpp
  ${PCB_ROOT}/core/registry.cpp ${PCB_ROOT}/core/hash.cpp ${PCB_ROOT}/core/fs.cpp
  ${PCB_ROOT}/core/model_path.cpp ${PCB_ROOT}/core/types.cpp)
target_include_directories(pcb_fuzz_manifest PUBLIC ${PCB_ROOT})
target_compile_options(pcb_fuzz_manifest PUBLIC -fsanitize=fuzzer-no-link,address,undefined
                       -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g -O1)
target_link_libraries(pcb_fuzz_manifest PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json)

foreach(target ply pcd off obj xyz kitti poses gt_log cloud_folder)
  add_executable(fuzz_${target} fuzz_${target}.cpp)
  target_compile_options(fuzz_${target} PRIVATE ${PCB_FUZZ_FLAGS})
  target_link_options(fuzz_${target} PRIVATE ${PCB_FUZZ_FLAGS})
  target_link_libraries(fuzz_${target} PRIVATE pcb_fuzz_readers)
endforeach()
add_executable(fuzz_manifest fuzz_manifest.cpp)
target_compile_options(fuzz_manifest PRIVATE ${PCB_FUZZ_FLAGS})
target_link_options(fuzz_manifest PRIVATE ${PCB_FUZZ_FLAGS})
target_link_libraries(fuzz_manifest PRIVATE pcb_fuzz_manifest)
