// Shared by the fuzz targets: the input bytes become a file with the reader's extension (the
// readers take paths, as users call them), the reader runs, and pcb::Error — the documented
// answer to bad input — is the only exception allowed through; anything else (another exception
// type, a sanitizer report, a crash) is a finding.
#pragma once

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>

#include "core/error.hpp"
#include "core/io.hpp"

namespace pcb::fuzz {

/// A file under /dev/shm (memory) named for this process, holding `data`.
inline std::string write_input(const uint8_t* data, size_t size, const std::string& name) {
    const std::string path =
        "/dev/shm/pcb_fuzz_" + std::to_string(static_cast<long>(getpid())) + "_" + name;
    FILE* f = std::fopen(path.c_str(), "wb");
    if (!f) __builtin_trap();
    if (size > 0 && std::fwrite(data, 1, size, f) != size) __builtin_trap();
    std::fclose(f);
    return path;
}

/// Runs `read`; pcb::Error is a refusal, fine; whatever else escapes is a finding.
template <class Read>
void expect_value_or_error(Read&& read) {
    try {
        read();
    } catch (const Error&) {
    }
}

/// The cloud reader of `name`'s extension on the input, with both non-finite policies.
inline void read_cloud_both_ways(const uint8_t* data, size_t size, const std::string& name) {
    const std::string path = write_input(data, size, name);
    ReadOptions drop;
    drop.non_finite = NonFinitePolicy::drop;
    expect_value_or_error([&] { read_cloud(path); });
    expect_value_or_error([&] { read_cloud(path, drop); });
    std::remove(path.c_str());
}

}  // namespace pcb::fuzz
