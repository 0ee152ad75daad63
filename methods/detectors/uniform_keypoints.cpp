// uniform: one keypoint per occupied voxel of a world-aligned grid (cell = floor(p / leaf_m) per
// axis, in double), snapped to the input: the keypoint is the voxel's input point nearest to
// the voxel's centroid (mean of its points, double; ties: lowest index), so source_index is
// always set. response = number of input points in the voxel (denser voxels first under the
// fixed-count protocol; equal counts keep index order). Non-finite points are ignored. Output
// sorted by source index; single-threaded, so threads do not matter.
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>

#include "core/error.hpp"
#include "core/registry.hpp"
#include "methods/detectors/keypoint_util.hpp"

namespace pcb {
namespace {

using Cell = std::array<int64_t, 3>;

struct Voxel {
    Vec3d sum = Vec3d::Zero();
    std::vector<size_t> members;  // indices into the finite part, ascending
};

Cell cell_of(const Vec3f& p, double leaf_m) {
    Cell c{};
    for (int d = 0; d < 3; ++d) {
        const double v = std::floor(static_cast<double>(p[d]) / leaf_m);
        if (!(std::abs(v) < 4.0e18))
            throw Error("uniform: leaf_m = " + std::to_string(leaf_m) +
                        " gives voxel indices beyond int64 for this cloud");
        c[static_cast<size_t>(d)] = static_cast<int64_t>(v);
    }
    return c;
}

struct UniformKeypoints final : Detector {
    static constexpr bool kSeedFree = true;  // no use of Context::seed
    double leaf_m;
    explicit UniformKeypoints(const Params& p) : leaf_m(p.real("leaf_m")) {}

    Keypoints detect(const Cloud& input, Context&) const override {
        const keypoints::FinitePart part = keypoints::finite_part(input, "uniform");
        std::map<Cell, Voxel> voxels;
        for (size_t i = 0; i < part.cloud.size(); ++i) {
            Voxel& v = voxels[cell_of(part.cloud.points[i], leaf_m)];
            v.sum += part.cloud.points[i].cast<double>();
            v.members.push_back(i);
        }
        std::vector<int64_t> indices;
        std::vector<float> response;
        for (const auto& [cell, v] : voxels) {
            const Vec3d centroid = v.sum / static_cast<double>(v.members.size());
            size_t best = v.members.front();
            double best_sq = std::numeric_limits<double>::infinity();
            for (const size_t i : v.members) {
                const double sq = (part.cloud.points[i].cast<double>() - centroid).squaredNorm();
                if (sq < best_sq) best_sq = sq, best = i;
            }
            indices.push_back(part.source[best]);
            response.push_back(static_cast<float>(v.members.size()));
        }
        return keypoints::keypoints_at(input, indices, response);
    }
};

PCB_REGISTER_DETECTOR("uniform", UniformKeypoints, 1,
                      "one keypoint per occupied voxel: the input point nearest the voxel "
                      "centroid; response = points in the voxel",
                      param("leaf_m", 0.05, positive(), "voxel edge length", "m"));

}  // namespace
}  // namespace pcb
