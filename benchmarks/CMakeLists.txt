find_package(benchmark REQUIRED)

# Our kernels beside their PCL / Open3D peers on the same input, in one binary per kernel.
add_executable(bench_nn bench_nn.cpp)
target_link_libraries(bench_nn PRIVATE pcb_objects benchmark::benchmark)

add_executable(bench_emd bench_emd.cpp)
target_link_libraries(bench_emd PRIVATE pcb_objects benchmark::benchmark)

find_package(OpenMP REQUIRED)
add_executable(bench_chamfer bench_chamfer.cpp)
target_link_libraries(bench_chamfer PRIVATE pcb_objects benchmark::benchmark OpenMP::OpenMP_CXX)

add_executable(bench_nuc bench_nuc.cpp)
target_link_libraries(bench_nuc PRIVATE pcb_objects benchmark::benchmark)

add_executable(bench_datasets_lidar bench_datasets_lidar.cpp)
target_link_libraries(bench_datasets_lidar PRIVATE pcb_objects benchmark::benchmark)

add_executable(bench_sampling bench_sampling.cpp)
target_link_libraries(bench_sampling PRIVATE pcb_objects benchmark::benchmark)

add_executable(bench_datasets bench_datasets.cpp)
target_link_libraries(bench_datasets PRIVATE pcb_objects benchmark::benchmark)

add_executable(bench_gng bench_gng.cpp)
target_link_libraries(bench_gng PRIVATE pcb_objects benchmark::benchmark)

add_executable(bench_sor bench_sor.cpp)
target_link_libraries(bench_sor PRIVATE pcb_objects benchmark::benchmark)

add_executable(bench_filters bench_filters.cpp)
target_link_libraries(bench_filters PRIVATE pcb_objects benchmark::benchmark)

add_executable(bench_registration bench_registration.cpp)
target_link_libraries(bench_registration PRIVATE pcb_objects benchmark::benchmark)

add_executable(bench_upsampling bench_upsampling.cpp)
target_link_libraries(bench_upsampling PRIVATE pcb_objects benchmark::benchmark)

add_executable(bench_report bench_report.cpp)
target_link_libraries(bench_report PRIVATE pcb_objects benchmark::benchmark)

add_executable(bench_fpfh bench_fpfh.cpp)
target_link_libraries(bench_fpfh PRIVATE pcb_objects benchmark::benchmark)

add_executable(bench_iss bench_iss.cpp)
target_link_libraries(bench_iss PRIVATE pcb_objects benchmark::benchmark OpenMP::OpenMP_CXX)

add_executable(bench_normals bench_normals.cpp)
target_link_libraries(bench_normals PRIVATE pcb_objects benchmark::benchmark)

add_executable(bench_learned bench_learned.cpp)
target_link_libraries(bench_learned PRIVATE pcb_objects benchmark::benchmark)

add_executable(bench_shot bench_shot.cpp)
target_link_libraries(bench_shot PRIVATE pcb_objects benchmark::benchmark)
add_executable(bench_harris bench_harris.cpp)
target_link_libraries(bench_harris PRIVATE pcb_objects benchmark::benchmark)
add_executable(bench_sift3d bench_sift3d.cpp)
target_link_libraries(bench_sift3d PRIVATE pcb_objects benchmark::benchmark)
