// One error type for the whole library: what went wrong and where (file, line, byte offset,
// JSON pointer). Library code throws it; the CLI prints it; the runner records it.
#pragma once

#include <stdexcept>
#include <string>

namespace pcb {

class Error : public std::runtime_error {
public:
    explicit Error(const std::string& what) : std::runtime_error(what) {}
};

/// Error raised by manifest validation; the CLI exits with status 2 for it.
class ManifestError : public Error {
public:
    explicit ManifestError(const std::string& what) : Error(what) {}
};

}  // namespace pcb
