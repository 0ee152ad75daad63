// Helpers shared by the metric tests (tests/test_metrics.cpp, tests/test_surface_metrics*.cpp)
// and the peer-data lookup of tests/test_io.cpp: calling a registered metric, reading one of its
// values, seeded random clouds, brute-force nearest-neighbour distances and the published peer
// files under tests/data/peers. Header-only.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "core/error.hpp"
#include "core/random.hpp"
#include "core/registry.hpp"
#include "test_util.hpp"

namespace pcb::test {

using Values = std::map<std::string, double>;

/// Runs the registered metric `metric` on `in` with the parameters `given` (defaults for the rest).
inline Values compute(const std::string& metric, const MetricInput& in,
                      const json& given = json::object()) {
    const MetricInfo* m = Registry::get().metric(metric);
    if (!m) throw Error("metric not registered: " + metric);
    return m->compute(in, resolve_params(m->params, given, "test"));
}

/// A metric input over `pred`, `gt` and optionally `mesh`, on two threads.
inline MetricInput input(const Cloud* pred, const Cloud* gt, const Mesh* mesh = nullptr) {
    MetricInput in;
    in.pred = pred, in.gt = gt, in.mesh = mesh, in.threads = 2;
    return in;
}

/// The named value; a failure (listing what was reported) when it is missing or unregistered.
inline double at(const Values& v, const std::string& name) {
    EXPECT_NE(Registry::get().output_for(name), nullptr) << name << " has no registered output";
    const auto it = v.find(name);
    if (it == v.end()) {
        std::string got;
        for (const auto& kv : v) got += " " + kv.first;
        ADD_FAILURE() << "no value " << name << "; reported:" << got;
        return std::numeric_limits<double>::quiet_NaN();
    }
    return it->second;
}

/// `n` points uniform in the cube [shift, shift + scale)^3, seeded.
inline Cloud random_cloud(size_t n, uint64_t seed, double scale = 1, double shift = 0) {
    std::mt19937_64 rng(seed);
    Cloud c;
    for (size_t i = 0; i < n; ++i)
        c.points.emplace_back(shift + scale * uniform01(rng), shift + scale * uniform01(rng),
                              shift + scale * uniform01(rng));
    return c;
}

/// For every point of `from`, the distance (in double) to its nearest point of `to`, by brute
/// force.
inline std::vector<double> brute_nn(const Cloud& from, const Cloud& to) {
    std::vector<double> d;
    for (const auto& p : from.points) {
        double best = std::numeric_limits<double>::infinity();
        for (const auto& q : to.points)
            best = std::min(best, (p.cast<double>() - q.cast<double>()).norm());
        d.push_back(best);
    }
    return d;
}

/// The path of a published peer file (tests/data/peers/README.md); a missing file fails the test.
inline std::string peer(const std::string& name) { return test_data("peers/" + name); }

/// A disk-metric run ("nuc", "nuc_geodesic"): its value and the pool statistics it recorded.
struct DiskMetricRun {
    double value = std::numeric_limits<double>::quiet_NaN();
    std::map<std::string, double> stats;
};

/// Runs `metric` with p and disks; it must report exactly one value, named `name` (default
/// "<metric>@<p>"), and pool statistics under that name.
inline DiskMetricRun run_disk_metric(const std::string& metric, const Cloud& pred, const Mesh& mesh,
                                     double p, int disks, uint64_t seed, int threads = 1,
                                     std::shared_ptr<MetricCache> cache = nullptr,
                                     std::string name = "") {
    const MetricInfo* m = Registry::get().metric(metric);
    if (!m) throw Error(metric + " is not registered");
    if (name.empty()) name = metric + "@" + json(p).dump();
    std::map<std::string, std::map<std::string, double>> pool;
    MetricInput in;
    in.pred = &pred, in.mesh = &mesh, in.seed = seed, in.threads = threads, in.pool_stats = &pool;
    in.cache = std::move(cache);
    const auto v = m->compute(in, resolve_params(m->params, {{"p", p}, {"disks", disks}}, "t"));
    DiskMetricRun out;
    EXPECT_EQ(v.size(), 1u);
    if (v.count(name))
        out.value = v.at(name);
    else
        ADD_FAILURE() << "no value " << name;
    EXPECT_EQ(pool.count(name), 1u) << "no pool stats under " << name;
    out.stats = pool[name];
    return out;
}

}  // namespace pcb::test
