#include "metrics/cache.hpp"

#include <thread>

#include "core/error.hpp"
#include "core/knn.hpp"

namespace pcb {

std::shared_ptr<MetricCache> make_metric_cache() { return std::make_shared<MetricCache>(); }

namespace {
// Returns slot, filling it with make() under the cache's lock (or without a cache).
template <class T, class Make>
std::shared_ptr<const T> cached(const MetricInput& in, std::shared_ptr<const T> MetricCache::*slot,
                                Make make) {
    if (!in.cache) return make();
    std::lock_guard<std::mutex> lock(in.cache->mutex);
    auto& value = (*in.cache).*slot;
    if (!value) value = make();
    return value;
}
}  // namespace

std::shared_ptr<const TwoWayDistances> two_way_distances(const MetricInput& in,
                                                         const char* metric) {
    if (!in.pred || in.pred->empty())
        throw Error(std::string(metric) + ": the method output P is empty");
    if (!in.gt || in.gt->empty())
        throw Error(std::string(metric) + ": no ground-truth points G (the dataset gives none)");
    return cached(in, &MetricCache::distances, [&] {
        auto d = std::make_shared<TwoWayDistances>();
        std::unique_ptr<KdTree> g_tree, p_tree;
        if (in.threads >= 2) {  // the two indexes are independent: build them side by side
            std::thread other([&] { g_tree = std::make_unique<KdTree>(in.gt->points); });
            p_tree = std::make_unique<KdTree>(in.pred->points);
            other.join();
        } else {
            g_tree = std::make_unique<KdTree>(in.gt->points);
            p_tree = std::make_unique<KdTree>(in.pred->points);
        }
        d->p_to_g = nn_distances(in.pred->points, *g_tree, in.threads, p_tree.get());
        d->g_to_p = nn_distances(in.gt->points, *p_tree, in.threads, g_tree.get());
        return std::shared_ptr<const TwoWayDistances>(d);
    });
}

std::shared_ptr<const MeshBvh> mesh_bvh(const MetricInput& in, const char* metric) {
    if (!in.mesh) throw Error(std::string(metric) + ": needs a ground-truth mesh (--mesh)");
    if (in.mesh->triangles.empty())
        throw Error(std::string(metric) + ": the ground-truth mesh has no faces");
    return cached(in, &MetricCache::bvh, [&] {
        return std::shared_ptr<const MeshBvh>(std::make_shared<MeshBvh>(*in.mesh));
    });
}

std::shared_ptr<const std::vector<SurfacePoint>> pred_on_mesh(const MetricInput& in,
                                                              const char* metric) {
    if (!in.pred || in.pred->empty())
        throw Error(std::string(metric) + ": the method output P is empty");
    const auto bvh = mesh_bvh(in, metric);
    return cached(in, &MetricCache::pred_on_mesh, [&] {
        return std::shared_ptr<const std::vector<SurfacePoint>>(
            std::make_shared<std::vector<SurfacePoint>>(
                closest_points(*bvh, in.pred->points, in.threads)));
    });
}

void add_pool_stats(const MetricInput& in, const std::string& value,
                    std::map<std::string, double> stats) {
    if (in.pool_stats) (*in.pool_stats)[value] = std::move(stats);
}

}  // namespace pcb
