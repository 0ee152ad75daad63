// apply, eval.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>

#include "core/error.hpp"
#include "core/io.hpp"
#include "core/pose_io.hpp"
#include "core/registry.hpp"
#include "harness/commands.hpp"
#include "harness/manifest.hpp"
#include "metrics/cache.hpp"

namespace pcb::cli {

namespace {

// --param errors are usage errors (exit 1), not manifest errors (exit 2).
template <class Info>
Params resolve_cli_params(const Info& info, const std::vector<std::string>& params) {
    try {
        return resolve_params(info.params, parse_assignments(params), "--param " + info.name);
    } catch (const ManifestError& e) {
        throw Error(e.what());
    }
}

}  // namespace

int apply(const std::string& method, const std::string& input, const std::string& output,
          const std::vector<std::string>& params, uint64_t seed, int threads,
          const std::string& non_finite) {
    const MethodInfo* m = Registry::get().method(method);
    if (!m)
        throw Error("unknown method '" + method +
                    "'; known: " + known_names(Registry::get().methods()));
    if (!m->is_cloud_stage())
        throw Error("method '" + method + "' is a " + to_string(m->kind()) +
                    ", not a cloud -> cloud stage (a filter or upsampler)");
    const Params p = resolve_cli_params(*m, params);
    ReadReport rep;
    ReadOptions ro;
    ro.report = &rep;
    ro.non_finite = non_finite_policy(non_finite);
    const Cloud in = read_cloud(input, ro);
    Context ctx{seed, threads};
    const Cloud out = m->make_cloud_stage(p)->apply(in, ctx);
    write_cloud(output, out);
    std::cerr << method << ": " << in.size() << " -> " << out.size() << " points, written to "
              << output;
    if (rep.dropped_nonfinite > 0)
        std::cerr << " (" << rep.dropped_nonfinite << " of the " << rep.points_read
                  << " input points had a non-finite coordinate and were dropped)";
    std::cerr << "\n";
    return 0;
}

namespace {

Keypoints read_keypoints(const std::string& path, const ReadOptions& ro) {
    Keypoints k;
    k.points = read_cloud(path, ro).points;
    k.source_index.assign(k.points.size(), -1);
    k.response.assign(k.points.size(), 0.f);
    return k;
}

}  // namespace

int eval(const EvalArgs& a) {
    const MetricInfo* m = Registry::get().metric(a.metric);
    if (!m)
        throw Error("unknown metric '" + a.metric +
                    "'; known: " + known_names(Registry::get().metrics()));
    const Params p = resolve_cli_params(*m, a.params);
    // Every file that was given is loaded; each metric says which inputs it lacks.
    Cloud pred, gt, cloud, cloud_b;
    Mesh mesh;
    Pose t_est, t_gt, t_ab;
    Keypoints kp_a, kp_b;
    MetricInput in;
    ReadOptions ro;
    ro.non_finite = non_finite_policy(a.non_finite);
    if (!a.pred.empty()) pred = read_cloud(a.pred, ro), in.pred = &pred, in.input = &pred;
    if (!a.gt.empty()) gt = read_cloud(a.gt, ro), in.gt = &gt;
    if (!a.mesh.empty()) mesh = read_mesh(a.mesh), in.mesh = &mesh;
    if (!a.t_est.empty()) t_est = read_pose_matrix(a.t_est), in.T_est = &t_est;
    if (!a.t_gt.empty()) t_gt = read_pose_matrix(a.t_gt), in.T_gt = &t_gt;
    if (!a.cloud.empty()) cloud = read_cloud(a.cloud, ro), in.source = &cloud;
    if (!a.kp_a.empty()) kp_a = read_keypoints(a.kp_a, ro), in.kp_a = &kp_a;
    if (!a.kp_b.empty()) kp_b = read_keypoints(a.kp_b, ro), in.kp_b = &kp_b;
    if (!a.t_ab.empty()) t_ab = read_pose_matrix(a.t_ab), in.T_ab = &t_ab;
    if (!a.cloud_b.empty()) cloud_b = read_cloud(a.cloud_b, ro), in.cloud_b = &cloud_b;
    in.seed = a.seed;
    in.threads = a.threads;
    in.cache = make_metric_cache();
    ojson out = ojson::object();
    for (const auto& [name, value] : m->compute(in, p)) out[name] = value;
    std::cout << out.dump() << "\n";
    return 0;
}

}  // namespace pcb::cli
