// torchscript_detector: a learned keypoint detector exported to TorchScript under the contract
// pcbench-learned/1 (docs/learned.md): forward(xyz[1,N,3], feat[1,N,F], nodes[1,M,3]) ->
// (kp[1,M,3], score[1,M]), sensor frame, metres. The harness does the seeded preprocessing of
// learned_input.hpp (N-point subset, normals features, FPS nodes), calls the model, applies the
// optional sigma threshold and NMS, and returns one keypoint per node kept: its position kp
// (source_index -1: not an input point) with response -score for ascending models (score =
// sigma, lower is better, so the fixed-count protocol's largest responses are the smallest
// sigmas) and score for descending ones. `usip` is the same adapter with the committed USIP
// model as its default.
#include "core/error.hpp"
#include "core/registry.hpp"
#include "methods/detectors/keypoint_util.hpp"
#include "methods/learned/learned_input.hpp"
#include "methods/learned/learned_params.hpp"
#include "methods/learned/torchscript_runtime.hpp"

namespace pcb {
namespace {

using namespace learned;

// The model is loaded (once per process, cached) when the stage is made, outside its timed call:
// a process's first load opens LibTorch (~1 s), which is not the method's own work.
struct LearnedDetector : Detector {
    std::string method;
    int64_t points, nodes;
    double node_subset, normal_radius_m, nms_radius_m, sigma_max;
    std::shared_ptr<const Model> net;
    LearnedDetector(std::string name, const Params& p)
        : method(std::move(name)),
          points(p.integer("points")),
          nodes(p.integer("nodes")),
          node_subset(p.real("node_subset")),
          normal_radius_m(p.real("normal_radius_m")),
          nms_radius_m(p.real("nms_radius_m")),
          sigma_max(p.real("sigma_max")),
          net(load_model(p.str("model"), ModelKind::detector, method)) {}

    Keypoints detect(const Cloud& input, Context& ctx) const override {
        const keypoints::FinitePart part = keypoints::finite_part(input, method);
        const ModelMeta& meta = net->meta();
        if (sigma_max > 0.0 && !meta.ascending)
            throw Error(method + ": sigma_max applies to sigma (score_order ascending) models; " +
                        net->path() + " has score_order descending");
        const Preprocess& pre = meta.preprocess;
        std::mt19937_64 rng = ctx.rng();
        const ModelPoints mp = model_points(
            part.cloud.points, static_cast<size_t>(points > 0 ? points : pre.points), meta.features,
            normal_radius_m > 0.0 ? normal_radius_m : pre.normal_radius_m, ctx.threads, rng);
        const std::vector<size_t> node_index = sample_nodes(
            mp.xyz,
            // a cloud with fewer points than M nodes: every point is a node
            std::min(mp.xyz.size(), static_cast<size_t>(nodes > 0 ? nodes : pre.nodes)),
            node_subset > 0.0 ? node_subset : pre.node_subset, rng);
        std::vector<Vec3f> node_xyz;
        for (const size_t i : node_index) node_xyz.push_back(mp.xyz[i]);
        const DetectorOutput out = net->detect(flat(mp.xyz), mp.features, flat(node_xyz));
        Keypoints kp;
        for (const size_t i :
             select_keypoints(out.kp, out.score, meta.ascending, sigma_max, nms_radius_m)) {
            kp.points.emplace_back(out.kp[i * 3], out.kp[i * 3 + 1], out.kp[i * 3 + 2]);
            kp.source_index.push_back(-1);
            kp.response.push_back(meta.ascending ? -out.score[i] : out.score[i]);
        }
        return kp;
    }
};

struct TorchscriptDetector final : LearnedDetector {
    explicit TorchscriptDetector(const Params& p) : LearnedDetector("torchscript_detector", p) {}
};
struct Usip final : LearnedDetector {
    explicit Usip(const Params& p) : LearnedDetector("usip", p) {}
};

PCB_REGISTER_DETECTOR("torchscript_detector", TorchscriptDetector, 1,
                      "a learned detector exported to TorchScript (contract pcbench-learned/1, "
                      "docs/learned.md): seeded N-point subset, normals, FPS nodes, the model's "
                      "keypoints and scores, optional sigma threshold and NMS",
                      learned::detector_params(""));
PCB_REGISTER_DETECTOR("usip", Usip, 1,
                      "USIP keypoints (Li & Lee, ICCV 2019), our PyTorch re-implementation "
                      "trained here (models/usip/): torchscript_detector with its model",
                      learned::detector_params("usip/usip.pt"));

}  // namespace
}  // namespace pcb
