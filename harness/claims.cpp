#include "harness/claims.hpp"

#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "core/error.hpp"
#include "harness/provenance.hpp"

namespace pcb {

namespace fs = std::filesystem;

RunClaims::RunClaims(const std::string& out_dir, double stale_after_s)
    : dir_((fs::path(out_dir) / "claims").string()), stale_after_s_(stale_after_s) {
    std::error_code ec;
    fs::create_directories(dir_, ec);
    if (ec) throw Error(dir_ + ": cannot create the claims folder: " + ec.message());
}

std::string RunClaims::path_of(const std::string& run_id) const { return dir_ + "/" + run_id; }

bool RunClaims::holder(const std::string& run_id, ClaimHolder& out) const {
    std::ifstream in(path_of(run_id));
    return static_cast<bool>(in >> out.pid >> out.host >> out.start);
}

namespace {
std::string text_of(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}
}  // namespace

bool RunClaims::stale(const std::string& path) const {
    std::error_code ec;
    const auto written = fs::last_write_time(path, ec);
    if (ec) return false;  // gone meanwhile: not ours to judge, try again
    const double age_s =
        std::chrono::duration<double>(fs::file_time_type::clock::now() - written).count();
    ClaimHolder h;
    std::ifstream in(path);
    if (!(in >> h.pid >> h.host >> h.start)) return age_s > 60.0;  // half-written by a killed one
    if (h.host == host_name())
        return h.pid > 0 && kill(static_cast<pid_t>(h.pid), 0) != 0 && errno == ESRCH;
    return age_s > stale_after_s_;
}

bool RunClaims::try_claim(const std::string& run_id) {
    const std::string path = path_of(run_id);
    for (int attempt = 0; attempt < 2; ++attempt) {
        const int fd = open(path.c_str(), O_CREAT | O_EXCL | O_WRONLY | O_CLOEXEC, 0644);
        if (fd >= 0) {
            const std::string text = std::to_string(static_cast<long>(getpid())) + " " +
                                     host_name() + " " + utc_now_iso() + "\n";
            const bool written =
                write(fd, text.data(), text.size()) == static_cast<ssize_t>(text.size());
            close(fd);
            if (!written) {
                unlink(path.c_str());
                throw Error(path + ": cannot write the run claim: " + std::strerror(errno));
            }
            return true;
        }
        if (errno != EEXIST)
            throw Error(path + ": cannot create the run claim: " + std::strerror(errno));
        if (attempt > 0) return false;
        const std::string seen = text_of(path);
        if (!stale(path)) return false;
        // Take the stale claim over: move it aside (of two takers one wins the rename), and put
        // it back when what was moved is not the claim judged stale (another taker's new one).
        const std::string aside = path + ".taken." + std::to_string(static_cast<long>(getpid()));
        if (rename(path.c_str(), aside.c_str()) != 0) return false;
        if (text_of(aside) != seen) {
            static_cast<void>(link(aside.c_str(), path.c_str()));  // fails when a newer one exists
            unlink(aside.c_str());
            return false;
        }
        unlink(aside.c_str());
    }
    return false;
}

void RunClaims::release(const std::string& run_id) { unlink(path_of(run_id).c_str()); }

}  // namespace pcb
