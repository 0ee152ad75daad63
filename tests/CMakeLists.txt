find_package(GTest REQUIRED)
include(GoogleTest)

file(GLOB PCB_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(pcb_tests ${PCB_TEST_SOURCES})
target_compile_options(pcb_tests PRIVATE ${PCB_WARNINGS})
target_link_libraries(pcb_tests PRIVATE pcb_objects GTest::gtest)
target_compile_definitions(pcb_tests PRIVATE
  PCB_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  PCB_TEST_DATA_DIR="${CMAKE_SOURCE_DIR}/tests/data"
  PCB_CLI="$<TARGET_FILE:pcbench>")
add_dependencies(pcb_tests pcbench)
gtest_discover_tests(pcb_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)

find_program(SYSTEM_PYTHON3 /usr/bin/python3)
if(SYSTEM_PYTHON3)
  add_test(NAME plot_py COMMAND ${SYSTEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/test_plot.py
           $<TARGET_FILE:pcbench> ${CMAKE_SOURCE_DIR})
  add_test(NAME ci_gate_py COMMAND ${SYSTEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/test_ci_gate.py
           $<TARGET_FILE:pcbench> ${CMAKE_SOURCE_DIR})
  set_tests_properties(ci_gate_py PROPERTIES TIMEOUT 600)
  # The USIP training code (learned/): primitives, losses, features vs the C++ normals kernel,
  # the training/evaluation split, a tiny training run.
  add_test(NAME learned_usip_py COMMAND ${SYSTEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/learned/test_usip.py
           $<TARGET_FILE:pcbench> ${CMAKE_SOURCE_DIR})
  set_tests_properties(learned_usip_py PROPERTIES TIMEOUT 600 ENVIRONMENT "OMP_WAIT_POLICY=PASSIVE")
  # The learned upsamplers' training code: primitives, losses against brute force (the EMD
  # against an exact assignment), network sizes, the mesh split, tiny training runs.
  add_test(NAME learned_upsampling_py COMMAND ${SYSTEM_PYTHON3}
           ${CMAKE_CURRENT_SOURCE_DIR}/learned/test_upsampling.py $<TARGET_FILE:pcbench> ${CMAKE_SOURCE_DIR})
  set_tests_properties(learned_upsampling_py PROPERTIES TIMEOUT 600
                       ENVIRONMENT "OMP_WAIT_POLICY=PASSIVE")
  # `pcbench submit` against a real one-node Slurm (scripts/slurm-local): root only; without
  # root it exits 77, which ctest reports as skipped (never as passed).
  add_test(NAME slurm_submit_py COMMAND ${SYSTEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/slurm/test_submit.py
           $<TARGET_FILE:pcbench> ${CMAKE_SOURCE_DIR})
  set_tests_properties(slurm_submit_py PROPERTIES TIMEOUT 600 SKIP_RETURN_CODE 77)
endif()
