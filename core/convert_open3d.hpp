// Conversions between pcb::Cloud and Open3D point clouds. Include only from adapter .cpp files:
// Open3D headers are slow to compile.
#pragma once

#include <open3d/geometry/PointCloud.h>

#include "core/types.hpp"

namespace pcb {

/// Positions, normals and colours (Open3D colours are doubles in [0, 1]; intensity has no slot).
open3d::geometry::PointCloud to_open3d(const Cloud& cloud);
/// Back to pcb::Cloud: positions, plus normals/colours where both `pc` and `like` have them.
/// Colours are rounded back to 8 bits. Intensity is not carried (Open3D has none).
Cloud from_open3d(const open3d::geometry::PointCloud& pc, const Cloud& like);

}  // namespace pcb
