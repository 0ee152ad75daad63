cmake_minimum_required(VERSION 3.22)
project(pcbench VERSION 0.1.0 LANGUAGES C CXX)  # C: for FindMPI, see below

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

option(PCB_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(PCB_BUILD_TESTS "Build the GoogleTest suite" ON)
option(PCB_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nanoflann REQUIRED)
find_package(Threads REQUIRED)
# Debian's VTK (pulled in by PCLConfig) names MPI::MPI_C without finding MPI itself.
find_package(MPI QUIET COMPONENTS C)
find_package(PCL 1.13 REQUIRED COMPONENTS common io filters search kdtree surface features keypoints registration sample_consensus)
find_package(Open3D REQUIRED)
# LibTorch (Debian libtorch-dev) for the TorchScript runtime of methods/learned/ only.
find_package(Torch REQUIRED)
# CGAL is header-only, but its exact number types call libgmp (libgmp-dev comes with libcgal-dev).
find_library(GMP_LIBRARY gmp REQUIRED)

set(PCB_WARNINGS -Wall -Wextra)
if(PCB_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# Build provenance (git commit + dirty flag), regenerated on every build, rewritten only when it
# changes so nothing recompiles needlessly.
set(PCB_BUILD_INFO ${CMAKE_BINARY_DIR}/generated/build_info.cpp)
add_custom_target(pcb_build_info
  COMMAND ${CMAKE_COMMAND} -DSRC=${CMAKE_SOURCE_DIR} -DOUT=${PCB_BUILD_INFO}
          -DVERSION=${PROJECT_VERSION} -DCOMPILER=${CMAKE_CXX_COMPILER_ID}-${CMAKE_CXX_COMPILER_VERSION}
          -DPCL_VER=${PCL_VERSION} -DOPEN3D_VER=${Open3D_VERSION}
          -P ${CMAKE_SOURCE_DIR}/cmake/build_info.cmake
  BYPRODUCTS ${PCB_BUILD_INFO}
  COMMENT "Recording build provenance")

file(GLOB PCB_SOURCES CONFIGURE_DEPENDS
  core/*.cpp kernels/*/*.cpp methods/*/*.cpp metrics/*.cpp datasets/*.cpp harness/*.cpp)
list(FILTER PCB_SOURCES EXCLUDE REGEX ".*/harness/main\\.cpp$")
# LibTorch's one translation unit builds as a module of its own, libpcb_torch.so, that the
# TorchScript runtime (methods/learned/torchscript_runtime.cpp) opens on the first model load:
# only it sees LibTorch's headers and flags, and a process that runs no learned stage never loads
# LibTorch (linked in, its operator registration would add ~1-2 s to every pcbench start).
set(PCB_TORCH_SOURCES ${CMAKE_SOURCE_DIR}/methods/learned/torch_module.cpp)
list(REMOVE_ITEM PCB_SOURCES ${PCB_TORCH_SOURCES})

# One object library: self-registering adapters stay linked (a static archive would drop them).
add_library(pcb_objects OBJECT ${PCB_SOURCES} ${PCB_BUILD_INFO})
add_dependencies(pcb_objects pcb_build_info)
target_include_directories(pcb_objects PUBLIC ${CMAKE_SOURCE_DIR})
target_include_directories(pcb_objects SYSTEM PUBLIC ${PCL_INCLUDE_DIRS})
target_compile_definitions(pcb_objects PUBLIC ${PCL_DEFINITIONS})
target_compile_options(pcb_objects PRIVATE ${PCB_WARNINGS})
target_link_libraries(pcb_objects PUBLIC
  Eigen3::Eigen nlohmann_json::nlohmann_json CLI11::CLI11 nanoflann::nanoflann Threads::Threads
  ${PCL_LIBRARIES} Open3D::Open3D ${GMP_LIBRARY})

# The FPFH pair loop vectorises only without errno on square roots and with its selects taken as
# non-trapping (values are unchanged: IEEE arithmetic either way, no reassociation, no FMA).
set_source_files_properties(kernels/fpfh/fpfh_kernel.cpp PROPERTIES
  COMPILE_OPTIONS "-fno-math-errno;-fno-trapping-math")
# The normals candidate loop likewise (its lane selects vectorise; no reassociation, no FMA).
set_source_files_properties(kernels/normals/normals_kernel.cpp PROPERTIES
  COMPILE_OPTIONS "-fno-math-errno;-fno-trapping-math")

add_library(pcb_torch MODULE ${PCB_TORCH_SOURCES})
set_target_properties(pcb_torch PROPERTIES PREFIX "lib" LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}
                                           CXX_VISIBILITY_PRESET hidden)
target_include_directories(pcb_torch PRIVATE ${CMAKE_SOURCE_DIR})
target_compile_options(pcb_torch PRIVATE ${PCB_WARNINGS})
target_link_libraries(pcb_torch PRIVATE torch)
target_link_libraries(pcb_objects PUBLIC ${CMAKE_DL_LIBS})
set_source_files_properties(methods/learned/torchscript_runtime.cpp PROPERTIES
  COMPILE_DEFINITIONS "PCB_TORCH_MODULE_PATH=\"$<TARGET_FILE:pcb_torch>\"")

add_executable(pcbench harness/main.cpp)
target_compile_options(pcbench PRIVATE ${PCB_WARNINGS})
target_link_libraries(pcbench PRIVATE pcb_objects)
add_dependencies(pcbench pcb_torch)  # opened at run time (pcb_tests depends on pcbench)

if(PCB_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(PCB_BUILD_BENCHMARKS AND EXISTS ${CMAKE_SOURCE_DIR}/benchmarks/CMakeLists.txt)
  add_subdirectory(benchmarks)
endif()
