// Work shared by the metrics of one run: nearest-neighbour distances between P and G, the BVH of
// the ground-truth mesh, and P projected onto it, each computed once however many metrics ask.
#pragma once

#include <memory>
#include <mutex>
#include <vector>

#include "core/mesh_bvh.hpp"
#include "core/registry.hpp"

namespace pcb {

struct TwoWayDistances {
    std::vector<double> p_to_g;  // d(p, G) for every p in P
    std::vector<double> g_to_p;  // d(g, P) for every g in G
};

struct MetricCache {
    std::mutex mutex;
    std::shared_ptr<const TwoWayDistances> distances;
    std::shared_ptr<const MeshBvh> bvh;
    std::shared_ptr<const std::vector<SurfacePoint>> pred_on_mesh;
};

std::shared_ptr<MetricCache> make_metric_cache();

/// d(p, G) and d(g, P); throws naming `metric` when P or G is empty.
/// Throws pcb::Error naming the metric, `what` and the first non-finite point's index when
/// `points` holds one (the surface distances are defined on finite points only).
void require_finite(const std::vector<Vec3f>& points, const char* metric, const char* what);

std::shared_ptr<const TwoWayDistances> two_way_distances(const MetricInput& in, const char* metric);

/// The BVH of the ground-truth mesh; throws naming `metric` when there is no mesh or no face.
std::shared_ptr<const MeshBvh> mesh_bvh(const MetricInput& in, const char* metric);

/// Closest surface point of every output point.
std::shared_ptr<const std::vector<SurfacePoint>> pred_on_mesh(const MetricInput& in,
                                                              const char* metric);

/// Records sufficient statistics for the pooled aggregate of `value` (no-op without a sink).
void add_pool_stats(const MetricInput& in, const std::string& value,
                    std::map<std::string, double> stats);

}  // namespace pcb
