// Our SHOT kernel: see shot_kernel.hpp for the definition and where the speed comes from.
#include "kernels/shot/shot_kernel.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>

#include "core/error.hpp"
#include "core/parallel.hpp"

namespace pcb::shot {
namespace {

// PCL's constants (impl/shot.hpp).
constexpr double kRad45 = 0.78539816339744830961566084581988;
constexpr double kRad90 = 1.5707963267948966192313216916398;
constexpr double kRad135 = 2.3561944901923449288469825374596;
constexpr double kRad180 = 3.1415926535897932384626433832795;
constexpr double kRadPi78 = 2.7488935718910690836548129603691;
constexpr int kMaxAngularSectors = 32;

// PCL's look-up tables (pcl/common/colors.h RGB2sRGB_LUT<float, 8>, XYZ2LAB_LUT<float, 4000>),
// with their float arithmetic (std::pow on floats is powf).
struct Luts {
    std::array<float, 256> srgb;
    std::array<float, 4000> f;
};
const Luts& luts() {
    static const Luts l = [] {
        Luts t;
        for (size_t i = 0; i < 256; ++i) {
            const float f = static_cast<float>(i) / static_cast<float>(255);
            t.srgb[i] = f > 0.04045 ? std::pow((f + 0.055f) / 1.055f, 2.4f) : f / 12.92f;
        }
        for (size_t i = 0; i < 4000; ++i) {
            const float f = static_cast<float>(i) / static_cast<float>(4000);
            t.f[i] = f > 0.008856f ? std::pow(f, 1.0f / 3.0f) : 7.87f * f + (16.0f / 116.0f);
        }
        return t;
    }();
    return l;
}

// Eigen's SSE dot of two Vector4f with a zero fourth lane: (a0 b0 + a2 b2) + (a1 b1 + 0).
inline float dot4(float a0, float a1, float a2, const float* b) {
    return (a0 * b[0] + a2 * b[2]) + (a1 * b[1] + 0.0f);
}

struct Neighbour {
    uint32_t j;  // sorted (grid) index
    float d2;
};

void gather(const RadiusGrid& g, const Vec3f& q, std::vector<Neighbour>& out) {
    out.clear();
    const float qx = q.x(), qy = q.y(), qz = q.z(), r2 = g.r2;
    const float* X = g.x.data();
    const float* Y = g.y.data();
    const float* Z = g.z.data();
    g.for_ranges(qx, qy, qz, [&](uint32_t lo, uint32_t hi) {
        for (uint32_t j = lo; j < hi; ++j) {
            const float dx = qx - X[j], dy = qy - Y[j], dz = qz - Z[j];
            const float d2 = dx * dx + dy * dy + dz * dz;
            if (d2 < r2) out.push_back({j, d2});
        }
    });
}

// PCL's getLocalRF on the neighbours `nb` of q within the frame's radius.
bool frame_from(const Surface& s, const Vec3f& q, const std::vector<Neighbour>& nb,
                std::vector<Neighbour>& valid, float rf[9]) {
    const RadiusGrid& g = s.grid;
    const double R = g.r;
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    double sum = 0.0;
    valid.clear();
    for (const Neighbour& n : nb) {
        const float px = g.x[n.j], py = g.y[n.j], pz = g.z[n.j];
        if (px == q.x() && py == q.y() && pz == q.z()) continue;
        const double e[3] = {static_cast<double>(px - q.x()), static_cast<double>(py - q.y()),
                             static_cast<double>(pz - q.z())};
        const double w = R - std::sqrt(static_cast<double>(n.d2));
        for (int a = 0; a < 3; ++a)
            for (int b = 0; b < 3; ++b) cov(a, b) += w * (e[a] * e[b]);
        sum += w;
        valid.push_back(n);
    }
    const int count = static_cast<int>(valid.size());
    if (count < 5) return false;
    cov /= sum;
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(cov);
    const Eigen::Vector3d ev = solver.eigenvalues();
    if (!std::isfinite(ev[0]) || !std::isfinite(ev[1]) || !std::isfinite(ev[2])) return false;
    Eigen::Vector3d v1 = solver.eigenvectors().col(2), v3 = solver.eigenvectors().col(0);
    auto diff = [&](const Neighbour& n, int a) {
        const float p = a == 0 ? g.x[n.j] : a == 1 ? g.y[n.j] : g.z[n.j];
        return static_cast<double>(p - q[a]);
    };
    auto dot = [&](const Neighbour& n, const Eigen::Vector3d& v) {
        return diff(n, 0) * v[0] + diff(n, 1) * v[1] + diff(n, 2) * v[2];
    };
    int plus_tangent = 0, plus_normal = 0;
    for (const Neighbour& n : valid) {
        if (dot(n, v1) >= 0) ++plus_tangent;
        if (dot(n, v3) >= 0) ++plus_normal;
    }
    plus_tangent = 2 * plus_tangent - count;
    plus_normal = 2 * plus_normal - count;
    if (plus_tangent == 0 || plus_normal == 0) {
        // PCL's tie rule reads the five neighbours around the median of FLANN's sorted list:
        // by distance, then by surface index.
        std::sort(valid.begin(), valid.end(), [&](const Neighbour& a, const Neighbour& b) {
            return a.d2 < b.d2 || (a.d2 == b.d2 && g.original[a.j] < g.original[b.j]);
        });
    }
    auto flip_by_median = [&](int& plus, Eigen::Vector3d& v) {
        if (plus == 0) {
            const int points = 5, median = count / 2;
            for (int i = -points / 2; i <= points / 2; ++i)
                if (dot(valid[static_cast<size_t>(median - i)], v) > 0) ++plus;
            if (plus < points / 2 + 1) v *= -1;
        } else if (plus < 0) {
            v *= -1;
        }
    };
    flip_by_median(plus_tangent, v1);
    flip_by_median(plus_normal, v3);
    const Eigen::Vector3f x = v1.cast<float>(), z = v3.cast<float>();
    const Eigen::Vector3f y = z.cross(x);
    for (int a = 0; a < 3; ++a) rf[a] = x[a], rf[3 + a] = y[a], rf[6 + a] = z[a];
    return true;
}

// PCL's interpolateSingleChannel / interpolateDoubleChannel for one query (kColour: both).
template <bool kColour>
void histogram(const Surface& s, const Vec3f& q, const float rf[9], const float ref_lab[3],
               const std::vector<Neighbour>& nb, float* shot) {
    const RadiusGrid& g = s.grid;
    const double radius = g.r;
    const double radius1_2 = radius / 2, radius3_4 = (radius * 3) / 4, radius1_4 = radius / 4;
    constexpr int shape_stride = kShapeBins + 1, colour_stride = kColourBins + 1;
    constexpr int to_colour = kSectors * shape_stride;
    const float* fx = rf;
    const float* fy = rf + 3;
    const float* fz = rf + 6;
    for (const Neighbour& n : nb) {
        const uint32_t j = n.j;
        // createBinDistanceShape: the cosine of the normal with the frame's z, in [0, 10].
        double cosine = dot4(s.nx[j], s.ny[j], s.nz[j], fz);
        if (cosine > 1.0) cosine = 1.0;
        if (cosine < -1.0) cosine = -1.0;
        double bin_shape = ((1.0 + cosine) * kShapeBins) / 2;
        double bin_colour = 0.0;
        if constexpr (kColour) {
            const float d =
                (std::fabs(ref_lab[0] - s.L[j]) +
                 ((std::fabs(ref_lab[1] - s.A[j]) + std::fabs(ref_lab[2] - s.B[j])) / 2)) /
                3;
            double cd = d;
            if (cd > 1.0) cd = 1.0;
            if (cd < 0.0) cd = 0.0;
            bin_colour = cd * kColourBins;
        }
        const float dx = g.x[j] - q.x(), dy = g.y[j] - q.y(), dz = g.z[j] - q.z();
        const double distance = std::sqrt(static_cast<double>(n.d2));
        if (std::abs(distance - 0.0) < 1e-15) continue;
        double x = dot4(dx, dy, dz, fx), y = dot4(dx, dy, dz, fy), z = dot4(dx, dy, dz, fz);
        if (std::abs(y) < 1e-30) y = 0;
        if (std::abs(x) < 1e-30) x = 0;
        if (std::abs(z) < 1e-30) z = 0;
        const unsigned bit4 = ((y > 0) || ((y == 0.0) && (x < 0))) ? 1 : 0;
        const unsigned bit3 = ((x > 0) || ((x == 0.0) && (y > 0))) ? !bit4 : bit4;
        int desc = static_cast<int>((bit4 << 3) + (bit3 << 2));
        desc = desc << 1;
        if ((x * y > 0) || (x == 0.0))
            desc += (std::abs(x) >= std::abs(y)) ? 0 : 4;
        else
            desc += (std::abs(x) > std::abs(y)) ? 4 : 0;
        desc += z > 0 ? 1 : 0;
        desc += (distance > radius1_2) ? 2 : 0;

        const int step_s = static_cast<int>(std::floor(bin_shape + 0.5));
        const int vol_s = desc * shape_stride;
        bin_shape -= step_s;
        double w_s = 1 - std::abs(bin_shape);
        if (bin_shape > 0)
            shot[vol_s + ((step_s + 1) % kShapeBins)] += static_cast<float>(bin_shape);
        else
            shot[vol_s + ((step_s - 1 + kShapeBins) % kShapeBins)] -= static_cast<float>(bin_shape);
        int step_c = 0, vol_c = 0;
        double w_c = 0.0;
        if constexpr (kColour) {
            step_c = static_cast<int>(std::floor(bin_colour + 0.5));
            vol_c = to_colour + desc * colour_stride;
            bin_colour -= step_c;
            w_c = 1 - std::abs(bin_colour);
            if (bin_colour > 0)
                shot[vol_c + ((step_c + 1) % kColourBins)] += static_cast<float>(bin_colour);
            else
                shot[vol_c + ((step_c - 1 + kColourBins) % kColourBins)] -=
                    static_cast<float>(bin_colour);
        }
        // A vote into the neighbouring volume `other` (the same bins), with `add` its weight.
        auto vote = [&](int other, float add) {
            shot[other * shape_stride + step_s] += add;
            if constexpr (kColour) shot[to_colour + other * colour_stride + step_c] += add;
        };
        auto weigh = [&](double add) {
            w_s += add;
            if constexpr (kColour) w_c += add;
        };
        // Radial shells.
        if (distance > radius1_2) {
            const double rd = (distance - radius3_4) / radius1_2;
            if (distance > radius3_4) {
                weigh(1 - rd);
            } else {
                weigh(1 + rd);
                vote(desc - 2, -static_cast<float>(rd));
            }
        } else {
            const double rd = (distance - radius1_4) / radius1_2;
            if (distance < radius1_4) {
                weigh(1 + rd);
            } else {
                weigh(1 - rd);
                vote(desc + 2, static_cast<float>(rd));
            }
        }
        // Elevation.
        double inclination_cos = z / distance;
        if (inclination_cos < -1.0) inclination_cos = -1.0;
        if (inclination_cos > 1.0) inclination_cos = 1.0;
        const double inclination = std::acos(inclination_cos);
        if (inclination > kRad90 || (std::abs(inclination - kRad90) < 1e-30 && z <= 0)) {
            const double id = (inclination - kRad135) / kRad90;
            if (inclination > kRad135) {
                weigh(1 - id);
            } else {
                weigh(1 + id);
                vote(desc + 1, -static_cast<float>(id));
            }
        } else {
            const double id = (inclination - kRad45) / kRad90;
            if (inclination < kRad45) {
                weigh(1 + id);
            } else {
                weigh(1 - id);
                vote(desc - 1, static_cast<float>(id));
            }
        }
        // Azimuth.
        if (y != 0.0 || x != 0.0) {
            const double azimuth = std::atan2(y, x);
            const int sel = desc >> 2;
            double ad = (azimuth - (-kRadPi78 + kRad45 * sel)) / kRad45;
            ad = std::max(-0.5, std::min(ad, 0.5));
            if (ad > 0) {
                weigh(1 - ad);
                vote((desc + 4) % kMaxAngularSectors, static_cast<float>(ad));
            } else {
                weigh(1 + ad);
                vote((desc - 4 + kMaxAngularSectors) % kMaxAngularSectors, -static_cast<float>(ad));
            }
        }
        shot[vol_s + step_s] += static_cast<float>(w_s);
        if constexpr (kColour) shot[vol_c + step_c] += static_cast<float>(w_c);
    }
    (void)kRad180;
}

// PCL's normalizeHistogram: divided by the L2 norm (a double sum of float squares).
void normalise(float* shot, int dim) {
    double acc = 0;
    for (int j = 0; j < dim; ++j) acc += shot[j] * shot[j];
    acc = std::sqrt(acc);
    for (int j = 0; j < dim; ++j) shot[j] /= static_cast<float>(acc);
}

}  // namespace

size_t Surface::bytes() const {
    return grid.size() * (sizeof(float) * 3 + sizeof(uint32_t)) + grid.start.size() * 4 +
           (nx.size() + L.size()) * 3 * sizeof(float);
}

void rgb_to_lab(uint8_t r, uint8_t g, uint8_t b, float& L, float& A, float& B2) {
    const Luts& t = luts();
    const float fr = t.srgb[r], fg = t.srgb[g], fb = t.srgb[b];
    const float x = fr * 0.412453f + fg * 0.357580f + fb * 0.180423f;
    const float y = fr * 0.212671f + fg * 0.715160f + fb * 0.072169f;
    const float z = fr * 0.019334f + fg * 0.119193f + fb * 0.950227f;
    float vx = x / 0.95047f, vy = y, vz = z / 1.08883f;
    auto f = [&](float v) {  // PCL's sXYZ_LUT[int(v * 4000)]; white's 4000 is past its end
        const int i = static_cast<int>(v * 4000);
        return t.f[static_cast<size_t>(std::min(3999, std::max(0, i)))];
    };
    vx = f(vx), vy = f(vy), vz = f(vz);
    L = 116.0f * vy - 16.0f;
    if (L > 100) L = 100.0f;
    A = 500.0f * (vx - vy);
    if (A > 120)
        A = 120.0f;
    else if (A < -120)
        A = -120.0f;
    B2 = 200.0f * (vy - vz);
    if (B2 > 120)
        B2 = 120.0f;
    else if (B2 < -120)
        B2 = -120.0f;
}

Surface make_surface(const std::vector<Vec3f>& points, const std::vector<Vec3f>& normals,
                     const std::vector<Rgb8>* colours, double r) {
    if (normals.size() != points.size())
        throw Error("shot: " + std::to_string(normals.size()) + " normals for " +
                    std::to_string(points.size()) + " points");
    if (colours && colours->size() != points.size())
        throw Error("shot: " + std::to_string(colours->size()) + " colours for " +
                    std::to_string(points.size()) + " points");
    for (size_t i = 0; i < points.size(); ++i)
        if (!points[i].allFinite() || !normals[i].allFinite())
            throw Error("shot: surface point " + std::to_string(i) +
                        " has a non-finite position or normal (the adapter leaves those out)");
    Surface s;
    s.grid = make_radius_grid(points, r);
    const size_t m = s.grid.size();
    s.nx.resize(m), s.ny.resize(m), s.nz.resize(m);
    if (colours) s.L.resize(m), s.A.resize(m), s.B.resize(m);
    for (size_t j = 0; j < m; ++j) {
        const uint32_t i = s.grid.original[j];
        s.nx[j] = normals[i].x(), s.ny[j] = normals[i].y(), s.nz[j] = normals[i].z();
        if (!colours) continue;
        const Rgb8& c = (*colours)[i];
        float L, A, B;
        rgb_to_lab(c.r, c.g, c.b, L, A, B);
        s.L[j] = L / 100.0f, s.A[j] = A / 120.0f, s.B[j] = B / 120.0f;
    }
    return s;
}

bool local_frame(const Surface& lrf, const Vec3f& q, float rf[9]) {
    std::vector<Neighbour> nb, valid;
    gather(lrf.grid, q, nb);
    return frame_from(lrf, q, nb, valid, rf);
}

std::vector<float> describe(const Surface& lrf, const Surface& surface,
                            const std::vector<Vec3f>& queries,
                            const std::vector<Rgb8>* query_colours, int threads) {
    const bool colour = query_colours != nullptr;
    if (colour && !surface.has_colour())
        throw Error("shot_color: the surface was built without colours");
    if (colour && query_colours->size() != queries.size())
        throw Error("shot_color: " + std::to_string(query_colours->size()) + " colours for " +
                    std::to_string(queries.size()) + " keypoints");
    const int dim = colour ? kColourDim : kShapeDim;
    std::vector<float> rows(queries.size() * static_cast<size_t>(dim),
                            std::numeric_limits<float>::quiet_NaN());
    const bool same = &lrf == &surface;
    parallel_chunks(queries.size(), threads, 8, [&](size_t lo, size_t hi, size_t) {
        std::vector<Neighbour> nb, nb_lrf, valid;
        for (size_t k = lo; k < hi; ++k) {
            const Vec3f& q = queries[k];
            if (!q.allFinite()) continue;
            float rf[9];
            gather(surface.grid, q, nb);
            if (!same) gather(lrf.grid, q, nb_lrf);
            if (!frame_from(lrf, q, same ? nb : nb_lrf, valid, rf)) continue;
            if (nb.size() < 5) continue;
            float* shot = rows.data() + k * static_cast<size_t>(dim);
            std::fill(shot, shot + dim, 0.0f);
            if (colour) {
                const Rgb8& c = (*query_colours)[k];
                float lab[3];
                rgb_to_lab(c.r, c.g, c.b, lab[0], lab[1], lab[2]);
                lab[0] /= 100.0f, lab[1] /= 120.0f, lab[2] /= 120.0f;
                histogram<true>(surface, q, rf, lab, nb, shot);
            } else {
                histogram<false>(surface, q, rf, nullptr, nb, shot);
            }
            normalise(shot, dim);
        }
    });
    return rows;
}

}  // namespace pcb::shot
