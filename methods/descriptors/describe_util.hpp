// The PCL-free part of the descriptor adapters' plumbing (descriptor_common.hpp holds the PCL
// part): parameters, input checks, unit normals and NaN rows. The conventions of
// descriptor_common.hpp apply; adapters that use no PCL type (fpfh) include only this header.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/params.hpp"
#include "core/types.hpp"

namespace pcb {

/// The `normal_radius_m` parameter every normal-using descriptor declares.
inline ParamSpec normal_radius_param() {
    return param("normal_radius_m", 0.1, positive(),
                 "radius of the normal estimation (PCL NormalEstimationOMP), used only when the "
                 "cloud has no normals",
                 "m");
}

/// Throws pcb::Error "<method>: ..." for an empty cloud, a partly filled field or keypoint
/// vectors of different lengths, or a source_index out of range.
void check_describe_input(const std::string& method, const Cloud& cloud, const Keypoints& kp);

/// normals_for(cloud, {normal_radius_m}, threads) scaled to unit length; a zero or non-finite
/// normal becomes NaN (undefined).
std::vector<Vec3f> unit_normals(const Cloud& cloud, double normal_radius_m, int threads);

bool is_finite(const Vec3f& v);

/// The search surface's index of each input point (descriptor_common.hpp's convention: the
/// finite points and, when `normals` is given, only those whose normal is defined), in input
/// order; -1 for a point left out.
std::vector<int64_t> surface_indices(const Cloud& cloud, const std::vector<Vec3f>* normals);

/// A Features of `rows` NaN rows.
Features nan_features(const std::string& method, int dim, size_t rows);

/// Sets to NaN every row whose values are all zero: a histogram with nothing in it (FPFH of a
/// point with no neighbour but itself, which PCL and Open3D return as zeros).
void nan_zero_rows(Features& out);

/// Sets to NaN every row holding a non-finite value, so that partly defined rows never reach
/// matching.
void nan_incomplete_rows(Features& out);

}  // namespace pcb
