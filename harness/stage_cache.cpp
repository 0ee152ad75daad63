#include "harness/stage_cache.hpp"

#include <cstdio>
#include <cstring>
#include <filesystem>

#include "core/error.hpp"
#include "core/fs.hpp"
#include "core/hash.hpp"
#include "harness/outputs.hpp"

namespace pcb {

namespace {
constexpr double kKeepAboveSeconds = 0.02;
constexpr size_t kHexSize = 64;

// A 64-bit checksum of a payload against accidental damage (not an adversary): four
// independent lanes of 8-byte words, multiply-rotate as in xxHash64, then the tail and the length
// mixed in. Written here because SHA-256 (core/hash) runs at ~100 MB/s, as slow as computing some
// of the outputs it would guard, and no allowed library has a fast hash.
uint64_t checksum64(const char* p, size_t n) {
    constexpr uint64_t k1 = 0x9e3779b185ebca87ULL, k2 = 0xc2b2ae3d27d4eb4fULL;
    auto round = [&](uint64_t h, uint64_t w) {
        h += w * k2;
        return ((h << 31) | (h >> 33)) * k1;
    };
    uint64_t h[4] = {k1 + k2, k2, 0, 0 - k1};
    size_t i = 0;
    for (; i + 32 <= n; i += 32)
        for (int j = 0; j < 4; ++j) {
            uint64_t w;
            std::memcpy(&w, p + i + 8 * j, 8);
            h[j] = round(h[j], w);
        }
    uint64_t out = splitmix64(h[0]) ^ splitmix64(h[1] + 1) ^ splitmix64(h[2] + 2) ^
                   splitmix64(h[3] + 3) ^ splitmix64(n);
    for (; i < n; ++i) out = splitmix64(out ^ static_cast<unsigned char>(p[i]));
    return out;
}

std::string checksum_hex(const char* p, size_t n) {
    char buf[17];
    std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(checksum64(p, n)));
    return std::string(buf, 16);
}

// A disk-tier file: SHA-256 of the key (hex), the payload's checksum (hex), the payload
// (encode_stage_output). A file written for another key (a hash-named file copied or left by an
// older run) or with a flipped byte anywhere is refused, so the output is computed again.
std::string disk_file_bytes(const std::string& key, const std::string& payload) {
    return sha256_hex(key) + checksum_hex(payload.data(), payload.size()) + payload;
}

StageOutput decode_disk_file(const std::string& key, const std::string& bytes,
                             const std::string& where) {
    constexpr size_t kHead = kHexSize + 16;
    if (bytes.size() < kHead || bytes.compare(0, kHexSize, sha256_hex(key)) != 0)
        throw Error(where + ": not this key's stage-cache file");
    if (bytes.compare(kHexSize, 16, checksum_hex(bytes.data() + kHead, bytes.size() - kHead)) != 0)
        throw Error(where + ": damaged (checksum)");
    return decode_stage_output(bytes.substr(kHead), where);
}
}  // namespace

void StageCache::set_disk(std::string dir) { disk_ = std::move(dir); }

size_t StageCache::disk_hits() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return disk_hits_;
}

size_t StageOutput::bytes() const {
    size_t b = sizeof(StageOutput) + cloud.points.size() * sizeof(Vec3f) +
               cloud.normals.size() * sizeof(Vec3f) + cloud.colors.size() * sizeof(Rgb8) +
               cloud.intensity.size() * sizeof(float);
    if (keypoints) b += keypoints->size() * (sizeof(Vec3f) + sizeof(int64_t) + sizeof(float));
    if (features) b += features->data.size() * sizeof(float) + features->descriptor.size();
    for (const auto& [name, v] : counts) b += name.size() + sizeof(v) + 32;
    return b;
}

StageCache::StageCache(size_t budget_bytes) : budget_(budget_bytes) {}

void StageCache::expect(const std::string& key) {
    std::lock_guard<std::mutex> lock(mutex_);
    ++slots_[key].uses;
}

void StageCache::release(const std::string& key) {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = slots_.find(key);
    if (it == slots_.end() || it->second.uses == 0) return;
    if (--it->second.uses > 0) return;
    forget(key);
}

StageCache::Ptr StageCache::get(const std::string& key, const std::function<StageOutput()>& make) {
    std::unique_lock<std::mutex> lock(mutex_);
    if (auto it = slots_.find(key); it != slots_.end() && it->second.value) {
        const std::shared_future<Ptr> f = *it->second.value;
        lock.unlock();
        return f.get();  // computed, or being computed by another run
    }
    std::promise<Ptr> promise;
    slots_[key].value = promise.get_future().share();
    ++computed_;
    lock.unlock();
    Ptr out;
    const std::string file =
        disk_.empty() ? "" : (std::filesystem::path(disk_) / (sha256_hex(key) + ".bin")).string();
    try {
        if (!file.empty()) {
            std::error_code ec;
            if (std::filesystem::exists(file, ec)) {
                try {
                    out = std::make_shared<const StageOutput>(
                        decode_disk_file(key, read_file(file), file));
                    lock.lock();
                    --computed_, ++disk_hits_;
                    lock.unlock();
                } catch (const std::exception&) {
                    out.reset();  // damaged or half there: computed instead
                }
            }
        }
        if (!out) {
            out = std::make_shared<const StageOutput>(make());
            if (!file.empty() && out->seconds >= kKeepAboveSeconds) {
                try {
                    atomic_write_string(file, disk_file_bytes(key, encode_stage_output(*out)));
                } catch (const std::exception&) {  // e.g. disk full: the memory tier still has it
                }
            }
        }
    } catch (...) {
        promise.set_exception(std::current_exception());
        lock.lock();
        forget(key);
        throw;
    }
    promise.set_value(out);
    lock.lock();
    auto it = slots_.find(key);
    if (it == slots_.end()) return out;  // a key nobody announced
    const size_t b = out->bytes();
    // Kept only when another run will ask, it was not cheap, and it fits the budget.
    if (it->second.uses > 1 && out->seconds >= kKeepAboveSeconds && bytes_ + b <= budget_) {
        it->second.bytes = b;
        bytes_ += b;
    } else {
        forget(key);
    }
    return out;
}

void StageCache::forget(const std::string& key) {
    auto it = slots_.find(key);
    if (it == slots_.end()) return;
    it->second.value.reset();
    bytes_ -= it->second.bytes;
    it->second.bytes = 0;
    if (it->second.uses == 0) slots_.erase(it);
}

size_t StageCache::computed() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return computed_;
}

size_t StageCache::kept_bytes() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return bytes_;
}

}  // namespace pcb
