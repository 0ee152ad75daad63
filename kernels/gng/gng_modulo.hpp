// x % d for a fixed 64-bit divisor d, exactly, without a division instruction: a signal's input
// index is rng() % n (core/random.hpp uniform_index), and a 64-bit `div` was ~5% of a signal.
// Granlund & Montgomery's (1994) round-up method, as in Hacker's Delight 10-8 and libdivide's
// branch-free u64 path: with l = ceil(log2 d) and m = floor(2^64 (2^l - d) / d) + 1 (< 2^64),
// t = floor(m x / 2^64) and q = (t + (x - t) / 2) / 2^(l-1) (integer halvings) equal floor(x / d)
// for every x < 2^64; the remainder is x - q d. Powers of two (l - 1 would not fit the shift for
// d = 1, and need no multiply) take a mask.
#pragma once

#include <cstdint>

namespace pcb::gng_detail {

class ExactModulo {
public:
    explicit ExactModulo(uint64_t d) : d_(d) {
        if ((d & (d - 1)) == 0) {  // d = 2^k (d >= 1)
            mask_ = d - 1;
            return;
        }
        const int l = 64 - __builtin_clzll(d - 1);  // 2^(l-1) < d < 2^l, l in [2, 64]
        const uint64_t two_l_minus_d = l == 64 ? 0 - d : (uint64_t{1} << l) - d;
        m_ = static_cast<uint64_t>((static_cast<U128>(two_l_minus_d) << 64) / d) + 1;
        shift_ = l - 1;
    }
    uint64_t operator()(uint64_t x) const {
        if (m_ == 0) return x & mask_;
        const auto t = static_cast<uint64_t>((static_cast<U128>(m_) * x) >> 64);
        const uint64_t q = (t + ((x - t) >> 1)) >> shift_;
        return x - q * d_;
    }

private:
    __extension__ typedef unsigned __int128 U128;  // GCC/Clang; the kernel is built with either
    uint64_t d_, m_ = 0, mask_ = 0;
    int shift_ = 0;
};

}  // namespace pcb::gng_detail
