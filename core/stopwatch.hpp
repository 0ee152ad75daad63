// Wall-clock timing of stages, metrics and runs (steady clock: never jumps).
#pragma once

#include <chrono>

namespace pcb {

using Clock = std::chrono::steady_clock;

/// Seconds from `t0` to now.
inline double seconds_since(Clock::time_point t0) {
    return std::chrono::duration<double>(Clock::now() - t0).count();
}

}  // namespace pcb
