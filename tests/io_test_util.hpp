// Helpers shared by tests/test_io.cpp and tests/test_io_errors.cpp: a per-test temp folder,
// byte composers for hand-written binary files, sample data and an error-message matcher.
#pragma once

#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <initializer_list>
#include <string>

#include "core/error.hpp"
#include "core/io.hpp"
#include "test_util.hpp"

namespace pcb::iotest {

namespace fs = std::filesystem;

/// Each test gets its own folder (pid + test suite + test name), removed afterwards.
class IoTest : public test::TempDirTest {};

/// Passes when `fn` throws a pcb::Error whose message contains every one of `pieces`.
template <class F>
::testing::AssertionResult throws_with(F&& fn, std::initializer_list<std::string> pieces) {
    try {
        fn();
    } catch (const Error& e) {
        const std::string msg = e.what();
        for (const std::string& p : pieces)
            if (msg.find(p) == std::string::npos)
                return ::testing::AssertionFailure()
                       << "message \"" << msg << "\" lacks \"" << p << "\"";
        return ::testing::AssertionSuccess() << msg;
    } catch (const std::exception& e) {
        return ::testing::AssertionFailure() << "threw a non-pcb exception: " << e.what();
    }
    return ::testing::AssertionFailure() << "did not throw";
}

/// Appends `v` in big-endian byte order (independent of the library's writer).
template <class T>
void put_be(std::string& out, T v) {
    unsigned char b[sizeof(T)];
    std::memcpy(b, &v, sizeof v);
    for (size_t i = sizeof(T); i-- > 0;) out.push_back(static_cast<char>(b[i]));
}

template <class T>
void put_le(std::string& out, T v) {
    char b[sizeof(T)];
    std::memcpy(b, &v, sizeof v);
    out.append(b, sizeof b);
}

/// Values chosen to catch precision loss: non-round decimals, tiny and large magnitudes.
inline Cloud sample_cloud(bool normals, bool colors, bool intensity) {
    Cloud c;
    c.points = {{0.1f, -2.5f, 3.14159274f},
                {1e-7f, 123456.789f, -0.333333343f},
                {-1e30f, 7.0f, 1.17549435e-38f}};
    if (normals)
        c.normals = {{0.f, 0.f, 1.f}, {0.577350259f, -0.577350259f, 0.577350259f}, {1, 0, 0}};
    if (colors) c.colors = {{255, 0, 7}, {1, 128, 254}, {0, 0, 0}};
    if (intensity) c.intensity = {0.f, 0.123456791f, 4095.5f};
    return c;
}

inline Mesh sample_mesh() {
    Mesh m;
    m.vertices = {{0.f, 0.f, 0.f}, {1.f, 0.f, 0.f}, {1.f, 1.f, 0.1f}, {0.f, 1.f, -0.7f}};
    m.triangles = {{0, 1, 2}, {0, 2, 3}};
    return m;
}

inline void expect_same(const Cloud& a, const Cloud& b) {
    ASSERT_EQ(a.size(), b.size());
    EXPECT_EQ(a.has_normals(), b.has_normals());
    EXPECT_EQ(a.has_colors(), b.has_colors());
    EXPECT_EQ(a.has_intensity(), b.has_intensity());
    for (size_t i = 0; i < a.size(); ++i) {
        EXPECT_EQ(a.points[i], b.points[i]) << "point " << i;
        if (a.has_normals() && b.has_normals()) {
            EXPECT_EQ(a.normals[i], b.normals[i]) << "normal " << i;
        }
        if (a.has_colors() && b.has_colors()) {
            EXPECT_TRUE(a.colors[i] == b.colors[i]) << "colour " << i;
        }
        if (a.has_intensity() && b.has_intensity()) {
            EXPECT_EQ(a.intensity[i], b.intensity[i]) << "intensity " << i;
        }
    }
}

inline void expect_same(const Mesh& a, const Mesh& b) {
    EXPECT_EQ(a.vertices, b.vertices);
    EXPECT_EQ(a.triangles, b.triangles);
}

}  // namespace pcb::iotest
