// Our FPFH kernel: see fpfh_kernel.hpp for the definition it follows (PCL 1.13's).
//
// Exactness: every pair's three bins are PCL's own. The fast loop (pair_codes) computes the
// features of a pair from five dot products through identities of the Darboux frame (valid for
// unit normals) and atan2 by a polynomial (error 2e-6 rad), and trusts the bins it gets only
// where no rounding can move them: the source choice away from an acos tie (|a1| and |a2| apart
// by more than 1e-6), |d x u| > 0.1 |d| and |f2| < 0.995 (where the identities keep their
// accuracy), and each value farther than 2e-4 (f1) or 3e-5 (f2, f3) of a bin from a bin edge.
// Every other pair (about 1 % on real views, and every pair of an exactly planar patch, where
// equal normals make every pair an acos tie) goes through pair_features + pair_bins: PCL's
// computePairFeatures and binning, with PCL's float operations in PCL's order (FLANN sums the
// squared distance x, y, z in turn; Eigen's 4-float dot product sums (x + z) + y; cross
// products and divisions elementwise). tests/test_fpfh.cpp checks the fast codes against PCL's
// maths pair by pair. Bin counts are integers, so neither threads nor order change them; what
// differs from PCL is the float rounding of its sums (PCL adds 100 / (n - 1) once per pair in
// float; the FPFH sums here run in double).
#include "kernels/fpfh/fpfh_kernel.hpp"

#include <atomic>
#include <cmath>
#include <limits>
#include <thread>

#include "core/error.hpp"

namespace pcb::fpfh {
namespace {

inline float dot3(const float a[3], const float b[3]) {  // Eigen Vector4f::dot, w = 0
    return (a[0] * b[0] + a[2] * b[2]) + a[1] * b[1];
}

inline void cross3(const float a[3], const float b[3], float out[3]) {
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

constexpr double kPi = 3.14159265358979323846;
const double kDPi = static_cast<double>(1.0f / (2.0f * static_cast<float>(kPi)));  // PCL's d_pi_

inline int clamp_bin(double t) {
    int b = static_cast<int>(std::floor(t));
    return b < 0 ? 0 : b >= kBins ? kBins - 1 : b;
}

}  // namespace

bool pair_features(const float p1[3], const float n1[3], const float p2[3], const float n2[3],
                   float& f1, float& f2, float& f3) {
    float dp[3] = {p2[0] - p1[0], p2[1] - p1[1], p2[2] - p1[2]};
    const float f4 = std::sqrt(dot3(dp, dp));
    if (f4 == 0.0f) return false;
    const float* u = n1;
    const float* o = n2;
    const float angle1 = dot3(n1, dp) / f4, angle2 = dot3(n2, dp) / f4;
    if (std::acos(std::fabs(angle1)) > std::acos(std::fabs(angle2))) {
        u = n2, o = n1;
        for (float& c : dp) c = -c;
        f3 = -angle2;
    } else {
        f3 = angle1;
    }
    float v[3], w[3];
    cross3(dp, u, v);
    const float vn = std::sqrt(dot3(v, v));
    if (vn == 0.0f) return false;
    for (float& c : v) c /= vn;
    cross3(u, v, w);
    f2 = dot3(v, o);
    f1 = std::atan2(dot3(w, o), dot3(u, o));
    return true;
}

void pair_bins(float f1, float f2, float f3, int bins[3]) {
    bins[0] = clamp_bin(kBins * ((static_cast<double>(f1) + kPi) * kDPi));
    bins[1] = kBins + clamp_bin(kBins * ((static_cast<double>(f2) + 1.0) * 0.5));
    bins[2] = 2 * kBins + clamp_bin(kBins * ((static_cast<double>(f3) + 1.0) * 0.5));
}

Grid make_grid(const std::vector<Vec3f>& points, const std::vector<Vec3f>& normals, double r) {
    if (normals.size() != points.size()) throw Error("fpfh: points and normals differ in count");
    for (const auto& p : points)
        if (!p.allFinite()) throw Error("fpfh: the surface has a non-finite point");
    Grid g;
    static_cast<RadiusGrid&>(g) = make_radius_grid(points, r);
    for (auto* v : {&g.nx, &g.ny, &g.nz}) v->resize(g.size());
    for (size_t s = 0; s < g.size(); ++s) {
        const auto& nn = normals[g.original[s]];
        g.nx[s] = nn.x(), g.ny[s] = nn.y(), g.nz[s] = nn.z();
    }
    return g;
}

namespace {

// Scratch of one thread: the neighbours of the current point (sorted indices and squared
// distances) and their pair codes.
struct Scratch {
    std::vector<uint32_t> nb;
    std::vector<float> d2;
    std::vector<uint32_t> code;  // b1 | b2 << 8 | b3 << 16, or kExact
};

// The sorted points within r of (qx, qy, qz), FLANN's test, into s.nb / s.d2.
void neighbours(const Grid& g, float qx, float qy, float qz, Scratch& s) {
    s.nb.clear(), s.d2.clear();
    g.for_ranges(qx, qy, qz, [&](uint32_t lo, uint32_t hi) {
        for (uint32_t j = lo; j < hi; ++j) {
            const float dx = qx - g.x[j], dy = qy - g.y[j], dz = qz - g.z[j];
            const float d2 = (dx * dx + dy * dy) + dz * dz;
            if (d2 < g.r2) s.nb.push_back(j), s.d2.push_back(d2);
        }
    });
}

// atan2 to about 2e-6 rad (tests: FastAtan2IsWithinItsMargin) (a degree-11 odd polynomial of atan
// on [0, 1] after octant folding); only ever used with a margin (see the file comment).
inline float atan2_poly(float y, float x) {
    const float ax = std::fabs(x), ay = std::fabs(y);
    const float mx = ax > ay ? ax : ay, mn = ax > ay ? ay : ax;
    const float a = mn / mx, s = a * a;
    float r = ((((-0.0117212f * s + 0.05265332f) * s - 0.11643287f) * s + 0.19354346f) * s -
               0.33262347f) *
                  s +
              0.99997726f;
    r *= a;
    r = ay > ax ? 1.57079637f - r : r;
    r = x < 0 ? 3.14159274f - r : r;
    return y < 0 ? -r : r;
}

}  // namespace

namespace detail {

float fast_atan2(float y, float x) { return atan2_poly(y, x); }

// Pair codes of source point (p, n) against the candidates b* [0, m) (a contiguous range of the
// grid): kOut for a candidate not within r (FLANN's test, the source as the query), else the
// bins PCL gives the pair (p = P1, candidate = P2), or kExact where the fast decisions are not
// certain. Written branch-free so that the compiler vectorises it.
void pair_codes(const float p[3], const float n[3], float r2, size_t m, const float* __restrict bx,
                const float* __restrict by, const float* __restrict bz, const float* __restrict bnx,
                const float* __restrict bny, const float* __restrict bnz,
                uint32_t* __restrict code) {
    const float k11_2pi = static_cast<float>(kBins * kDPi);
    const float px = p[0], py = p[1], pz = p[2], n0 = n[0], n1 = n[1], n2 = n[2];
    for (size_t i = 0; i < m; ++i) {
        const float dx = bx[i] - px, dy = by[i] - py, dz = bz[i] - pz;  // p2 - p1
        const float ss = (dx * dx + dy * dy) + dz * dz;  // FLANN's sum ((-d)^2 = d^2)
        const bool out = !(ss < r2);
        const float mx = bnx[i], my = bny[i], mz = bnz[i];
        const float dot1 = (n0 * dx + n2 * dz) + n1 * dy, dot2 = (mx * dx + mz * dz) + my * dy;
        // PCL: swap when acos|dot1 / f4| > acos|dot2 / f4|; certain when |dot1| and |dot2| are
        // apart by more than 1e-6 f4 (the quotients then differ by more than acos can merge).
        const float A1 = std::fabs(dot1), A2 = std::fabs(dot2), f4 = std::sqrt(ss);
        const bool swap = A1 < A2;
        const bool near_tie = std::fabs(A1 - A2) <= 1e-6f * f4;
        // PCL's Darboux frame u = n_src, v = d x u / |d x u|, w = u x v (d from the source),
        // through identities for unit u, o: (d x u).o = d.(n1 x n2) either way round,
        // |d x u|^2 = |d|^2 - (d.u)^2, w.o |d x u| = d.o - (d.u)(u.o); f1 = atan2(w.o, u.o).
        const float du = swap ? -dot2 : dot1, dn = swap ? -dot1 : dot2;
        const float uo = (n0 * mx + n2 * mz) + n1 * my;
        const float cx = n1 * mz - n2 * my, cy = n2 * mx - n0 * mz, cz = n0 * my - n1 * mx;
        const float det = (dx * cx + dy * cy) + dz * cz;
        const float vn2 = ss - du * du, vn = std::sqrt(vn2 > 0.0f ? vn2 : 0.0f);
        const float f3 = du / f4, f2 = det / vn;
        const float t1 = (atan2_poly(dn - du * uo, uo * vn) + 3.14159265f) * k11_2pi;
        const float t2 = (f2 + 1.0f) * 5.5f, t3 = (f3 + 1.0f) * 5.5f;
        // Truncation (vectorises; a t below 0 has a fraction below the margin: exact path).
        const int i1 = static_cast<int>(t1), i2 = static_cast<int>(t2), i3 = static_cast<int>(t3);
        const float e1 = t1 - static_cast<float>(i1), e2 = t2 - static_cast<float>(i2),
                    e3 = t3 - static_cast<float>(i3);
        // The identities lose accuracy when d is near u (|d x u| small) or o near v (f2 near
        // +-1): those pairs, near ties, degenerate pairs and values within 2e-4 (f1) or 3e-5
        // (f2, f3) of a bin edge take PCL's own maths.
        const bool exact = near_tie | !(ss > 0.0f) | !(vn2 > 0.01f * ss) | !(f2 * f2 < 0.99f) |
                           !(e1 > 2e-4f) | !(e1 < 1.0f - 2e-4f) | !(e2 > 3e-5f) |
                           !(e2 < 1.0f - 3e-5f) | !(e3 > 3e-5f) | !(e3 < 1.0f - 3e-5f);
        const int b1 = std::min(kBins - 1, std::max(0, i1));
        const int b2 = std::min(kBins - 1, std::max(0, i2));
        const int b3 = std::min(kBins - 1, std::max(0, i3));
        const uint32_t bins = static_cast<uint32_t>(b1) | static_cast<uint32_t>(kBins + b2) << 8 |
                              static_cast<uint32_t>(2 * kBins + b3) << 16;
        code[i] = out ? kOut : exact ? kExact : bins;
    }
}

}  // namespace detail

using detail::kExact;
using detail::kOut;
using detail::pair_codes;

SpfhTable::SpfhTable(const std::vector<Vec3f>& points, const std::vector<Vec3f>& normals, double r)
    : grid_(make_grid(points, normals, r)),
      spfh_(grid_.size() * kDim, 0.0f),
      done_(grid_.size(), 0) {}

size_t SpfhTable::bytes() const {
    return spfh_.size() * sizeof(float) + done_.size() +
           grid_.size() * (6 * sizeof(float) + sizeof(uint32_t)) +
           grid_.start.size() * sizeof(uint32_t);
}

void SpfhTable::ensure(const std::vector<uint32_t>& needed, int threads) {
    std::vector<uint32_t> todo;  // sorted indices missing a row, ascending
    for (const uint32_t i : needed)
        if (!done_[i]) todo.push_back(i);
    if (todo.empty()) return;
    const Grid& g = grid_;
    // slot[i]: position of sorted point i in todo, or -1. A pair whose both points are to do is
    // computed once, by the lower index, for both; `outside[k]`, the points before k that are not
    // to do, lets a range of lower indices that are all to do be skipped whole.
    std::vector<int32_t> slot(g.size(), -1);
    for (size_t t = 0; t < todo.size(); ++t) slot[todo[t]] = static_cast<int32_t>(t);
    std::vector<uint32_t> outside(g.size() + 1, 0);
    for (size_t k = 0; k < g.size(); ++k) outside[k + 1] = outside[k] + (slot[k] < 0);

    // Per thread: 33 bin counts and |N(p)| - 1 (the neighbours but itself) per point to do.
    constexpr size_t kStride = kDim + 1;
    const int parts = std::max(1, std::min<int>(threads, static_cast<int>(todo.size() / 64 + 1)));
    std::vector<std::vector<uint32_t>> bins(static_cast<size_t>(parts));
    std::vector<size_t> pairs(static_cast<size_t>(parts), 0);
    std::atomic<size_t> next{0};
    constexpr size_t kChunk = 64;
    auto work = [&](int part) {
        auto& h = bins[static_cast<size_t>(part)];
        h.assign(todo.size() * kStride, 0);
        Scratch s;
        size_t made = 0;
        for (;;) {
            const size_t lo = next.fetch_add(kChunk);
            if (lo >= todo.size()) break;
            const size_t hi = std::min(todo.size(), lo + kChunk);
            for (size_t t = lo; t < hi; ++t) {
                const uint32_t i = todo[t];
                const float p[3] = {g.x[i], g.y[i], g.z[i]}, n[3] = {g.nx[i], g.ny[i], g.nz[i]};
                uint32_t* own = h.data() + t * kStride;
                g.for_ranges(p[0], p[1], p[2], [&](uint32_t from, uint32_t to) {
                    if (to <= i && outside[to] == outside[from]) return;  // all done by them
                    const size_t m = to - from;
                    if (s.code.size() < m) s.code.resize(m);
                    pair_codes(p, n, g.r2, m, &g.x[from], &g.y[from], &g.z[from], &g.nx[from],
                               &g.ny[from], &g.nz[from], s.code.data());
                    for (size_t k = 0; k < m; ++k) {
                        const uint32_t c = s.code[k];
                        if (c == kOut) continue;
                        const uint32_t j = from + static_cast<uint32_t>(k);
                        const int32_t other = slot[j];
                        // Itself, and lower-index neighbours to do (they counted the pair for
                        // both): nothing here.
                        if (j == i || (j < i && other >= 0)) continue;
                        ++made;
                        ++own[kDim];
                        uint32_t* theirs =
                            other >= 0 ? h.data() + size_t(other) * kStride : nullptr;
                        if (theirs) ++theirs[kDim];
                        if (c != kExact) {
                            ++own[c & 0xff], ++own[(c >> 8) & 0xff], ++own[c >> 16];
                            if (theirs)
                                ++theirs[c & 0xff], ++theirs[(c >> 8) & 0xff], ++theirs[c >> 16];
                            continue;
                        }
                        // PCL's maths, both ways (they differ only at an exact acos tie).
                        const float q[3] = {g.x[j], g.y[j], g.z[j]},
                                    qn[3] = {g.nx[j], g.ny[j], g.nz[j]};
                        float f1, f2, f3;
                        int b[3];
                        if (pair_features(p, n, q, qn, f1, f2, f3)) {
                            pair_bins(f1, f2, f3, b);
                            ++own[b[0]], ++own[b[1]], ++own[b[2]];
                        }
                        if (theirs && pair_features(q, qn, p, n, f1, f2, f3)) {
                            pair_bins(f1, f2, f3, b);
                            ++theirs[b[0]], ++theirs[b[1]], ++theirs[b[2]];
                        }
                    }
                });
            }
        }
        pairs[static_cast<size_t>(part)] = made;
    };
    if (parts == 1) {
        work(0);
    } else {
        std::vector<std::thread> pool;
        for (int t = 1; t < parts; ++t) pool.emplace_back(work, t);
        work(0);
        for (auto& th : pool) th.join();
    }
    // Integer counts summed over threads: the same whatever the split. Each bin holds PCL's
    // 100 / (|N(p)| - 1) per pair.
    for (size_t t = 0; t < todo.size(); ++t) {
        uint64_t c[kStride] = {};
        for (const auto& h : bins)
            for (size_t b = 0; b < kStride; ++b) c[b] += h[t * kStride + b];
        float* row = spfh_.data() + size_t{todo[t]} * kDim;
        const float incr = c[kDim] > 0 ? 100.0f / static_cast<float>(c[kDim]) : 0.0f;
        for (int b = 0; b < kDim; ++b)
            row[b] = static_cast<float>(static_cast<double>(c[b]) * incr);
        done_[todo[t]] = 1;
    }
    computed_ += todo.size();
    for (const size_t p : pairs) pairs_ += p;
}

std::vector<float> describe(SpfhTable& table, const std::vector<Vec3f>& queries, int threads) {
    const Grid& g = table.grid();
    std::vector<float> out(queries.size() * kDim, std::numeric_limits<float>::quiet_NaN());
    if (queries.empty()) return out;
    // The neighbours of every query, then their SPFHs (once each), then the weighted sums.
    std::vector<std::vector<uint32_t>> nb(queries.size());
    std::vector<std::vector<float>> d2(queries.size());
    const int parts = std::max(1, std::min<int>(threads, static_cast<int>(queries.size())));
    auto run = [&](auto&& fn) {
        std::atomic<size_t> next{0};
        auto loop = [&] {
            Scratch s;
            for (size_t q; (q = next.fetch_add(1)) < queries.size();) fn(q, s);
        };
        std::vector<std::thread> pool;
        for (int t = 1; t < parts; ++t) pool.emplace_back(loop);
        loop();
        for (auto& th : pool) th.join();
    };
    run([&](size_t q, Scratch& s) {
        neighbours(g, queries[q].x(), queries[q].y(), queries[q].z(), s);
        nb[q] = s.nb, d2[q] = s.d2;
    });
    std::vector<uint8_t> need(g.size(), 0);
    for (const auto& v : nb)
        for (const uint32_t j : v) need[j] = 1;
    std::vector<uint32_t> needed;
    for (uint32_t j = 0; j < g.size(); ++j)
        if (need[j]) needed.push_back(j);
    table.ensure(needed, threads);
    run([&](size_t q, Scratch&) {
        if (nb[q].empty()) return;  // PCL: no neighbour, NaN
        // Accumulated in double (PCL: float bins, double part sums), so that the difference
        // from PCL is PCL's own rounding.
        double hist[kDim] = {};
        double sum[3] = {0, 0, 0};
        for (size_t k = 0; k < nb[q].size(); ++k) {
            if (d2[q][k] == 0) continue;  // the query itself (or a point where it is)
            const float weight = 1.0f / d2[q][k];
            const float* row = table.row(nb[q][k]);
            for (int b = 0; b < kDim; ++b) {
                const float v = row[b] * weight;
                sum[b / kBins] += v;
                hist[b] += v;
            }
        }
        float* dst = out.data() + q * kDim;
        for (int b = 0; b < kDim; ++b) {
            const double s = sum[b / kBins], factor = s != 0 ? 100.0 / s : 0.0;
            dst[b] = static_cast<float>(hist[b] * factor);
        }
    });
    return out;
}

}  // namespace pcb::fpfh
