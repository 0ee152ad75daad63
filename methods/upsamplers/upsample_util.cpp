#include "methods/upsamplers/upsample_util.hpp"

#include <algorithm>
#include <cmath>

#include "core/error.hpp"
#include "core/fps.hpp"
#include "core/knn.hpp"
#include "core/parallel.hpp"

namespace pcb {

ParamSpec ratio_param() {
    return param("ratio", 4.0, in_range(1.0, 64.0),
                 "output points per input point: exactly round(ratio * N) are returned (FPS "
                 "down when the method makes more; fewer are counted as points_short)");
}

size_t finite_count(const Cloud& cloud) {
    return static_cast<size_t>(std::count_if(cloud.points.begin(), cloud.points.end(),
                                             [](const Vec3f& p) { return p.allFinite(); }));
}

size_t upsample_target(const Cloud& input, double ratio) {
    const size_t n = finite_count(input);
    if (n == 0) return 0;
    return std::max<size_t>(1, static_cast<size_t>(std::llround(ratio * static_cast<double>(n))));
}

double mean_nn_spacing(const std::vector<Vec3f>& points, int threads) {
    if (points.size() < 2) return 0.0;
    const KdTree tree(points);
    std::vector<double> d(points.size());
    parallel_ranges(points.size(), threads_for(points.size(), threads, 4096),
                    [&](size_t lo, size_t hi, size_t) {
                        for (size_t i = lo; i < hi; ++i) {
                            const std::vector<size_t> nn = tree.knn(points[i], 2);
                            const size_t j = nn[0] == i ? nn[1] : nn[0];
                            d[i] = (points[i].cast<double>() - points[j].cast<double>()).norm();
                        }
                    });
    double sum = 0.0;  // in index order: the same for any thread count
    for (double v : d) sum += v;
    return sum / static_cast<double>(points.size());
}

Cloud fit_to_target(Cloud made, size_t target, Context& ctx, const std::string& method) {
    made.check(method + " output");
    Cloud finite = finite_points(made);
    if (finite.empty()) throw Error(method + ": made no finite point");
    ctx.counts["points_made"] = static_cast<double>(finite.size());
    if (finite.size() <= target) {
        ctx.counts["points_short"] = static_cast<double>(target - finite.size());
        return finite;
    }
    ctx.counts["points_short"] = 0.0;
    const std::vector<size_t> picks =
        farthest_point_sample(finite.points, target, 0, std::max(1, ctx.threads));
    Cloud out = finite.empty_like(target);
    for (size_t k : picks) out.push_from(finite, k);
    return out;
}

}  // namespace pcb
