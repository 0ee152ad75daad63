// Statistics of organised depth images, computed alike on the real Kinect frames of
// tests/data/real (read here from the PCD bytes, organised, NaN pixels kept) and on our depth
// camera's scans (reprojected into their pixels): valid share, depth quantisation step, plane-fit
// noise against depth, the invalid band beside depth edges (the projector's shadow) and the share
// of invalid pixels against colour brightness (test_kinect_realism.cpp).
#pragma once

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "core/types.hpp"
#include "datasets/depth_camera.hpp"

namespace pcb::kinect {

/// An organised depth image: per pixel the camera-frame point (NaN where no depth) and colour.
struct DepthImage {
    int W = 0, H = 0;
    std::vector<Vec3f> xyz;
    std::vector<Rgb8> rgb;  // empty when unknown
    double fx = 0, cx = 0;  // estimated from the points (real) or the camera (ours)
    bool valid(int u, int v) const { return std::isfinite(xyz[size_t(v) * W + u].z()); }
    float z(int u, int v) const { return xyz[size_t(v) * W + u].z(); }
};

// LZF decompression (liblzf's format, which PCD binary_compressed uses).
inline std::vector<uint8_t> lzf_decompress(const uint8_t* in, size_t size, size_t out_size) {
    std::vector<uint8_t> out;
    out.reserve(out_size);
    size_t i = 0;
    while (i < size) {
        const unsigned ctrl = in[i++];
        if (ctrl < 32) {
            out.insert(out.end(), in + i, in + i + ctrl + 1);
            i += ctrl + 1;
            continue;
        }
        size_t len = ctrl >> 5;
        if (len == 7) len += in[i++];
        const size_t back = ((ctrl & 31u) << 8) + in[i++] + 1;
        const size_t from = out.size() - back;
        for (size_t k = 0; k < len + 2; ++k) out.push_back(out[from + k]);
    }
    return out;
}

/// fx and cx of the camera that made the points (pixel column u against x/z) by least squares over
/// the valid pixels: x/z = (u - cx)/fx.
inline void estimate_fx_cx(DepthImage& img) {
    double n = 0, su = 0, sa = 0, suu = 0, sua = 0;
    for (int v = 0; v < img.H; v += 4)
        for (int u = 0; u < img.W; u += 4) {
            if (!img.valid(u, v)) continue;
            const Vec3f& p = img.xyz[size_t(v) * img.W + u];
            const double a = p.x() / p.z();
            n += 1, su += u, sa += a, suu += double(u) * u, sua += u * a;
        }
    const double slope = (n * sua - su * sa) / (n * suu - su * su);  // 1/fx
    const double icpt = (sa - slope * su) / n;                       // -cx/fx
    img.fx = 1.0 / slope;
    img.cx = -icpt * img.fx;
}

/// A 640×480 binary_compressed PCD with fields x y z rgb(a), 4 bytes each, NaN pixels kept.
inline DepthImage read_organised_pcd(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    std::ostringstream s;
    s << in.rdbuf();
    const std::string file = s.str();
    const std::string marker = "DATA binary_compressed\n";
    const size_t data = file.find(marker);
    DepthImage img;
    EXPECT_NE(data, std::string::npos) << path;
    if (data == std::string::npos) return img;
    std::istringstream header(file.substr(0, data));
    for (std::string line; std::getline(header, line);) {
        if (line.rfind("WIDTH", 0) == 0) img.W = std::stoi(line.substr(6));
        if (line.rfind("HEIGHT", 0) == 0) img.H = std::stoi(line.substr(7));
    }
    const size_t n = size_t(img.W) * img.H;
    const auto* p = reinterpret_cast<const uint8_t*>(file.data()) + data + marker.size();
    uint32_t compressed = 0, raw = 0;
    std::memcpy(&compressed, p, 4);
    std::memcpy(&raw, p + 4, 4);
    const std::vector<uint8_t> cols = lzf_decompress(p + 8, compressed, raw);
    EXPECT_EQ(cols.size(), 16 * n) << path;
    img.xyz.resize(n);
    img.rgb.resize(n);
    for (size_t i = 0; i < n; ++i) {
        float f[3];
        for (int a = 0; a < 3; ++a) std::memcpy(&f[a], cols.data() + 4 * (a * n + i), 4);
        const bool ok = std::isfinite(f[0]) && std::isfinite(f[1]) && std::isfinite(f[2]);
        const float nan = std::numeric_limits<float>::quiet_NaN();
        img.xyz[i] = ok ? Vec3f(f[0], f[1], f[2]) : Vec3f(nan, nan, nan);
        uint32_t c;
        std::memcpy(&c, cols.data() + 4 * (3 * n + i), 4);
        img.rgb[i] = {uint8_t(c >> 16), uint8_t(c >> 8), uint8_t(c)};
    }
    estimate_fx_cx(img);
    return img;
}

/// Our scan's returns put back into their pixels (each return lies on its pixel's ray).
inline DepthImage image_of_scan(const Cloud& cloud, const PinholeCamera& cam) {
    DepthImage img;
    img.W = cam.width, img.H = cam.height;
    const float nan = std::numeric_limits<float>::quiet_NaN();
    img.xyz.assign(size_t(img.W) * img.H, Vec3f(nan, nan, nan));
    if (cloud.has_colors()) img.rgb.assign(img.xyz.size(), Rgb8{});
    for (size_t k = 0; k < cloud.size(); ++k) {
        const Vec3f& p = cloud.points[k];
        const long u = std::lround(cam.fx * p.x() / p.z() + cam.cx);
        const long v = std::lround(cam.fy * p.y() / p.z() + cam.cy);
        if (u < 0 || v < 0 || u >= img.W || v >= img.H) continue;
        img.xyz[size_t(v) * img.W + u] = p;
        if (cloud.has_colors()) img.rgb[size_t(v) * img.W + u] = cloud.colors[k];
    }
    img.fx = cam.fx, img.cx = cam.cx;
    return img;
}

inline double valid_fraction(const DepthImage& img) {
    size_t n = 0;
    for (const auto& p : img.xyz) n += std::isfinite(p.z());
    return double(n) / img.xyz.size();
}

/// The spacing of the distinct depth values within ±window·z0 of z0, scaled to z0 by z² (the
/// disparity law): the mean of gap / z_mid² over consecutive levels, times z0²; gaps over 2.5×
/// the median (empty levels) are left out. 0 when fewer than 5 levels.
inline double quantisation_step(const DepthImage& img, double z0, double window = 0.04) {
    std::vector<float> zs;
    for (const auto& p : img.xyz)
        if (std::isfinite(p.z()) && std::abs(p.z() - z0) <= window * z0) zs.push_back(p.z());
    std::sort(zs.begin(), zs.end());
    zs.erase(std::unique(zs.begin(), zs.end()), zs.end());
    if (zs.size() < 5) return 0;
    std::vector<double> c;
    for (size_t i = 1; i < zs.size(); ++i) {
        const double mid = 0.5 * (zs[i] + zs[i - 1]);
        c.push_back((zs[i] - zs[i - 1]) / (mid * mid));
    }
    std::vector<double> sorted = c;
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    const double med = sorted[sorted.size() / 2];
    double sum = 0;
    size_t n = 0;
    for (double x : c)
        if (x <= 2.5 * med) sum += x, ++n;
    return sum / n * z0 * z0;
}

/// Plane-fit residual std of `patch`×`patch` tiles with every pixel valid, binned by the tile's
/// mean depth (bins of `bin_m` from 0.5 m); per bin the `quantile` of the tiles' residual std
/// (the planar tiles are the quiet ones).
struct NoiseBin {
    double z = 0, sigma = 0;
    size_t tiles = 0;
};
inline std::vector<NoiseBin> planar_noise(const DepthImage& img, int patch = 10,
                                          double bin_m = 0.25, double quantile = 0.25) {
    const int bins = 20;
    std::vector<std::vector<double>> sig(bins), zs(bins);
    for (int v0 = 0; v0 + patch <= img.H; v0 += patch)
        for (int u0 = 0; u0 + patch <= img.W; u0 += patch) {
            Eigen::Vector3d mean = Eigen::Vector3d::Zero();
            bool ok = true;
            for (int v = v0; v < v0 + patch && ok; ++v)
                for (int u = u0; u < u0 + patch && ok; ++u) {
                    ok = img.valid(u, v);
                    if (ok) mean += img.xyz[size_t(v) * img.W + u].cast<double>();
                }
            if (!ok) continue;
            const double n = double(patch) * patch;
            mean /= n;
            Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
            for (int v = v0; v < v0 + patch; ++v)
                for (int u = u0; u < u0 + patch; ++u) {
                    const Eigen::Vector3d d = img.xyz[size_t(v) * img.W + u].cast<double>() - mean;
                    C += d * d.transpose();
                }
            Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C / n);
            const int b = int((mean.z() - 0.5) / bin_m);
            if (b < 0 || b >= bins) continue;
            sig[b].push_back(std::sqrt(std::max(0.0, es.eigenvalues()[0])));
            zs[b].push_back(mean.z());
        }
    std::vector<NoiseBin> out;
    for (int b = 0; b < bins; ++b) {
        if (sig[b].size() < 20) continue;
        std::sort(sig[b].begin(), sig[b].end());
        double zm = 0;
        for (double z : zs[b]) zm += z;
        out.push_back(
            {zm / zs[b].size(), sig[b][size_t(quantile * (sig[b].size() - 1))], sig[b].size()});
    }
    return out;
}

/// sigma = k·z² fitted to the bins (least squares, weighted by tiles).
inline double noise_coeff(const std::vector<NoiseBin>& bins) {
    double num = 0, den = 0;
    for (const auto& b : bins) {
        const double z2 = b.z * b.z;
        num += b.tiles * b.sigma * z2;
        den += b.tiles * z2 * z2;
    }
    return den > 0 ? num / den : 0;
}

/// Runs of invalid pixels along an image row between two valid pixels whose depths (taken two
/// pixels beyond the run, past the edge pixels) differ by more than `min_jump_m`: width in
/// pixels, near and far depth, and which side the near surface is on.
struct ShadowEvent {
    int width = 0;
    double z_near = 0, z_far = 0;
    bool near_on_right = false;
    /// The width a projector `baseline_m` beside the camera shadows: f·b·(1/z_near − 1/z_far).
    double predicted(double fx, double baseline_m) const {
        return fx * baseline_m * (1 / z_near - 1 / z_far);
    }
};
inline std::vector<ShadowEvent> shadow_events(const DepthImage& img, double min_jump_m = 0.15,
                                              int max_width = 80) {
    std::vector<ShadowEvent> out;
    for (int v = 0; v < img.H; ++v) {
        int u = 0;
        while (u < img.W) {
            if (img.valid(u, v)) {
                ++u;
                continue;
            }
            int e = u;
            while (e < img.W && !img.valid(e, v)) ++e;
            // Invalid run [u, e).
            const int l = u - 2, r = e + 1;
            if (u >= 2 && r < img.W && e - u <= max_width && img.valid(l, v) &&
                img.valid(u - 1, v) && img.valid(r, v) && img.valid(e, v)) {
                const double zl = img.z(l, v), zr = img.z(r, v);
                if (std::abs(zl - zr) > min_jump_m) {
                    ShadowEvent s;
                    s.width = e - u;
                    s.near_on_right = zr < zl;
                    s.z_near = std::min(zl, zr);
                    s.z_far = std::max(zl, zr);
                    out.push_back(s);
                }
            }
            u = e;
        }
    }
    return out;
}

/// Over the events with the near side on `near_on_right` and a predicted width of at least
/// `min_pred_px`: the median of width / predicted (predicted for `baseline_m`), and their count.
inline double shadow_ratio(const DepthImage& img, const std::vector<ShadowEvent>& ev,
                           bool near_on_right, double baseline_m, size_t& count,
                           double min_pred_px = 4) {
    std::vector<double> r;
    for (const auto& s : ev)
        if (s.near_on_right == near_on_right && s.predicted(img.fx, baseline_m) >= min_pred_px)
            r.push_back(s.width / s.predicted(img.fx, baseline_m));
    count = r.size();
    if (r.empty()) return 0;
    std::nth_element(r.begin(), r.begin() + r.size() / 2, r.end());
    return r[r.size() / 2];
}

/// Invalid share of pixels against the colour's brightness ((r + g + b) / 3, in `bins` equal
/// bins of 0..255), using `colours` (one per pixel, known where depth is not); pixels within
/// `border_px` of the image border left
/// out.
inline std::vector<double> invalid_by_brightness(const DepthImage& img,
                                                 const std::vector<Rgb8>& colours, int bins,
                                                 std::vector<size_t>* counts = nullptr,
                                                 int border_px = 32) {
    std::vector<size_t> all(bins, 0), bad(bins, 0);
    for (int v = border_px; v < img.H - border_px; ++v)
        for (int u = border_px; u < img.W - border_px; ++u) {
            const Rgb8& c = colours[size_t(v) * img.W + u];
            const int b = std::min(bins - 1, int((c.r + c.g + c.b) / 3.0 / 256.0 * bins));
            ++all[b];
            bad[b] += !img.valid(u, v);
        }
    std::vector<double> out(bins, 0);
    for (int b = 0; b < bins; ++b) out[b] = all[b] ? double(bad[b]) / all[b] : 0;
    if (counts) *counts = all;
    return out;
}

}  // namespace pcb::kinect
