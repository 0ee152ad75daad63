// Normals for stages that need them (Harris 3D, FPFH, SHOT, ...): PCL's NormalEstimationOMP over
// a radius neighbourhood, oriented towards a viewpoint. Declared PCL-free so any adapter can
// call it; the PCL work is in normals.cpp.
#pragma once

#include "core/types.hpp"

namespace pcb {

struct NormalOptions {
    /// Neighbourhood radius of the plane fit. No default: every caller passes its stage's
    /// parameter (the schemas hold the defaults).
    double radius_m;
    /// Normals are flipped to face this point. A sensor's view has the sensor at its origin, so
    /// the default orients every normal towards the sensor (PCL's default viewpoint too).
    Vec3f viewpoint = Vec3f::Zero();
};

/// The cloud's own normals when it has them, else estimated: PCL NormalEstimationOMP (the
/// least-squares plane of the points within radius_m, PCL's eigen solver; each point is
/// independent, so the result does not depend on `threads`). A point with fewer than 3
/// neighbours gets a NaN normal (PCL's convention): describers treat it as undefined.
std::vector<Vec3f> normals_for(const Cloud& cloud, const NormalOptions& options, int threads);

/// The same, always estimated (ignores normals the cloud carries).
std::vector<Vec3f> estimate_normals(const Cloud& cloud, const NormalOptions& options, int threads);

}  // namespace pcb
