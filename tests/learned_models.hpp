// The tiny TorchScript models of tests/learned/make_tiny_models.py, made once per script version
// into the system temp folder (pcb_tiny_models_<script hash>: every test process of one build
// shares them; a folder is renamed into place whole, so concurrent test processes are safe).
// Without a working /usr/bin/python3 + torch the test that asks fails with a message saying to
// run scripts/setup: never a silent skip.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <stdexcept>
#include <string>

#include "core/fs.hpp"
#include "core/hash.hpp"
#include "test_util.hpp"

namespace pcb::test {

inline std::string tiny_models_dir() {
    namespace fs = std::filesystem;
    static const std::string dir = [] {
        const std::string script =
            std::string(PCB_SOURCE_DIR) + "/tests/learned/make_tiny_models.py";
        const std::string hash = sha256_hex(read_file(script)).substr(0, 16);
        const fs::path final_dir = fs::temp_directory_path() / ("pcb_tiny_models_" + hash);
        if (fs::exists(final_dir / "done")) return final_dir.string();
        const fs::path tmp = final_dir.string() + ".tmp-" + std::to_string(::getpid());
        fs::remove_all(tmp);
        const CommandResult r = run_command({"/usr/bin/python3", script, tmp.string()});
        if (r.status != 0)
            throw std::runtime_error(
                "tests/learned/make_tiny_models.py failed (status " + std::to_string(r.status) +
                "): " + r.err +
                "\nthe learned-method tests need /usr/bin/python3 with torch: run scripts/setup");
        std::error_code ec;
        fs::rename(tmp, final_dir, ec);  // another process may have won: use its folder
        fs::remove_all(tmp, ec);
        if (!fs::exists(final_dir / "done"))
            throw std::runtime_error("tiny models missing from " + final_dir.string());
        return final_dir.string();
    }();
    return dir;
}

/// `<tiny models>/<name>.pt`.
inline std::string tiny_model(const std::string& name) {
    return tiny_models_dir() + "/" + name + ".pt";
}

}  // namespace pcb::test
