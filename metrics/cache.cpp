#include "metrics/cache.hpp"

#include <exception>
#include <thread>

#include "core/error.hpp"
#include "kernels/common/nn_grid.hpp"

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

void require_finite(const std::vector<Vec3f>& points, const char* metric, const char* what) {
    size_t bad = 0, first = 0;
    for (size_t i = 0; i < points.size(); ++i)
        if (!points[i].allFinite() && bad++ == 0) first = i;
    if (bad > 0)
        throw Error(std::string(metric) + ": " + what + " has " + std::to_string(bad) +
                    " non-finite point(s) (the first at index " + std::to_string(first) +
                    "); surface distances need finite points: drop them first (e.g. a "
                    "pass_through stage)");
}

std::shared_ptr<const TwoWayDistances> two_way_distances(const MetricInput& in,
                                                         const char* metric) {
    if (!in.pred || in.pred->empty())
        throw Error(std::string(metric) + ": the method output P is empty");
    if (!in.gt || in.gt->empty())
        throw Error(std::string(metric) + ": no ground-truth points G (the dataset gives none)");
    require_finite(in.pred->points, metric, "the method output P");
    require_finite(in.gt->points, metric, "the ground truth G");
    return cached(in, &MetricCache::distances, [&] {
        // Exact NN distances from a uniform grid over each side (kernels/common/nn_grid.hpp).
        auto d = std::make_shared<TwoWayDistances>();
        std::unique_ptr<NnGrid> g_grid, p_grid;
        if (in.threads >= 2) {          // the two indexes are independent: build them side by side
            std::exception_ptr failed;  // rethrown here: an exception may not leave a thread
            std::thread other([&] {
                try {
                    g_grid = std::make_unique<NnGrid>(in.gt->points);
                } catch (...) {
                    failed = std::current_exception();
                }
            });
            try {
                p_grid = std::make_unique<NnGrid>(in.pred->points);
            } catch (...) {
                other.join();
                throw;
            }
            other.join();
            if (failed) std::rethrow_exception(failed);
        } else {
            g_grid = std::make_unique<NnGrid>(in.gt->points);
            p_grid = std::make_unique<NnGrid>(in.pred->points);
        }
        d->p_to_g = g_grid->distances(in.pred->points, in.threads);
        d->g_to_p = p_grid->distances(in.gt->points, in.threads);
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
