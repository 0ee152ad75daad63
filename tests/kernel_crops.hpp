// Crops of real-density views shared by the kernel tests (test_fpfh, test_normals_kernel): the
// points of a raw 640x480 room_scan view around its middle pixel, and of a lidar_street scan
// around a point about 8 m from the sensor.
#pragma once

#include <gtest/gtest.h>

#include <cmath>

#include "core/registry.hpp"

namespace pcb::test {

/// The points of `c` within `radius` of its point `centre` (all fields).
inline Cloud crop(const Cloud& c, size_t centre, double radius) {
    Cloud out = c.empty_like();
    for (size_t i = 0; i < c.size(); ++i)
        if (c.points[i].allFinite() && (c.points[i] - c.points[centre]).norm() < radius)
            out.push_from(c, i);
    return out;
}

/// The raw 640x480 room_scan view 0 within `radius` of its middle pixel's point.
inline Cloud room_view_crop(double radius) {
    const DatasetInfo& room = *Registry::get().dataset("room_scan");
    const Params p = resolve_params(room.params, {{"image_scale", 1.0}}, "test");
    const Cloud view = room.make(p, room.items(p).front(), 1).input;
    EXPECT_GT(view.size(), 250000u);  // the raw 640x480 view
    size_t centre = view.size() / 2;
    while (!view.points[centre].allFinite()) ++centre;
    return crop(view, centre, radius);
}

/// lidar_street scan 0 within `radius` of its first point about 8 m from the sensor.
inline Cloud lidar_crop(double radius) {
    const DatasetInfo& lidar = *Registry::get().dataset("lidar_street");
    const Params p = resolve_params(lidar.params, {{"scans", 1}}, "test");
    const Cloud scan = lidar.make(p, lidar.items(p).front(), 1).input;
    size_t centre = 0;
    for (size_t i = 0; i < scan.size(); ++i)
        if (scan.points[i].allFinite() && std::fabs(scan.points[i].norm() - 8.0f) < 0.5f) {
            centre = i;
            break;
        }
    return crop(scan, centre, radius);
}

}  // namespace pcb::test
