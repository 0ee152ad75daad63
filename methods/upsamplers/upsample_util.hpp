// The output-size protocol every upsampler follows: a `ratio` parameter (default 4)
// and exactly round(ratio * N) output points, N = the input's finite points. A method that
// makes more is cut down by farthest point sampling (core/fps: first pick = the first point
// made, deterministic, every field of the picked points kept); one that makes fewer returns all
// it made, and the record says how many were missing. PCL-free.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "core/params.hpp"
#include "core/stage.hpp"
#include "core/types.hpp"

namespace pcb {

/// The shared `ratio` parameter: output points per finite input point (default 4).
ParamSpec ratio_param();

/// Finite points of `cloud`.
size_t finite_count(const Cloud& cloud);

/// round(ratio * finite_count(input)), at least 1 for a cloud with a finite point.
size_t upsample_target(const Cloud& input, double ratio);

/// Mean distance from each point to its nearest other point (k-d tree, double), the scale the
/// upsamplers' automatic radii are multiples of. 0 for fewer than 2 points.
double mean_nn_spacing(const std::vector<Vec3f>& points, int threads);

/// Applies the protocol to what a method made: FPS down to `target` points when `made` has
/// more finite points, else all its finite points. Non-finite points are dropped. Writes
/// ctx.counts "points_made" (finite points the method made) and "points_short" (target minus
/// what was returned, 0 when the count is exact). Throws pcb::Error naming `method` when
/// nothing finite was made.
Cloud fit_to_target(Cloud made, size_t target, Context& ctx, const std::string& method);

}  // namespace pcb
