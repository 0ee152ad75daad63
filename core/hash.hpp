// Stable hashing and seed derivation. SHA-256 (FIPS 180-4) names runs: the same canonical JSON
// gives the same run id on every machine. Seeds are derived with SplitMix64 so that results do
// not depend on run order, --jobs or the thread count.
#pragma once

#include <cstdint>
#include <string>

namespace pcb {

/// SHA-256 of `data` as 64 lowercase hex characters.
std::string sha256_hex(const std::string& data);

/// First 64 bits of SHA-256(data), big-endian.
uint64_t hash64(const std::string& data);

/// SplitMix64 finaliser (Steele, Lea, Flood 2014).
uint64_t splitmix64(uint64_t x);

/// Seed for a named sub-stream of `base`: splitmix64(base ^ hash64(tag)).
uint64_t derive_seed(uint64_t base, const std::string& tag);

}  // namespace pcb
