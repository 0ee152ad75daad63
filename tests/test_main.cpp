// The test binary's main: a worker process of an isolated sweep is this same executable
// (harness/worker.hpp), so the methods the tests register exist in its workers too.
#include <gtest/gtest.h>

#include "harness/worker.hpp"

int main(int argc, char** argv) {
    if (pcb::is_worker_invocation(argc, argv)) return pcb::worker_main(argc, argv);
    ::testing::InitGoogleTest(&argc, argv);
    return RUN_ALL_TESTS();
}
