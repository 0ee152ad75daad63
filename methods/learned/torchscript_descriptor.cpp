// torchscript_descriptor: a learned descriptor exported to TorchScript under the contract
// pcbench-learned/1 (docs/learned.md): forward(xyz[1,N,3], feat[1,N,F], kp[1,K,3]) ->
// desc[1,K,D], rows L2-normalised by the model, sensor frame, metres. The harness gives it the
// seeded N-point subset and features of learned_input.hpp and the keypoint positions; a
// keypoint whose position is not finite gets a NaN row (undefined, dropped before matching)
// without reaching the model. `usip_desc` is the same adapter with the committed model as its
// default. Features are named after the method, of the model's dim.
#include <cmath>
#include <limits>

#include "core/error.hpp"
#include "core/registry.hpp"
#include "methods/descriptors/describe_util.hpp"
#include "methods/detectors/keypoint_util.hpp"
#include "methods/learned/learned_input.hpp"
#include "methods/learned/learned_params.hpp"
#include "methods/learned/torchscript_runtime.hpp"

namespace pcb {
namespace {

using namespace learned;

// The model is loaded (once per process, cached) when the stage is made, as torchscript_detector's
// (the harness times a descriptor's whole stage, so a process's first load is in its time_s when
// no learned detector ran before it).
struct LearnedDescriptor : Descriptor {
    std::string method;
    int64_t points;
    double normal_radius_m;
    std::shared_ptr<const Model> net;
    LearnedDescriptor(std::string name, const Params& p)
        : method(std::move(name)),
          points(p.integer("points")),
          normal_radius_m(p.real("normal_radius_m")),
          net(load_model(p.str("model"), ModelKind::descriptor, method)) {}

    Features describe(const Cloud& cloud, const Keypoints& kp, Context& ctx) const override {
        check_describe_input(method, cloud, kp);
        const keypoints::FinitePart part = keypoints::finite_part(cloud, method);
        const ModelMeta& meta = net->meta();
        const int dim = static_cast<int>(meta.dim);
        Features out = nan_features(method, dim, kp.size());
        std::vector<Vec3f> queries;
        std::vector<size_t> which;
        for (size_t k = 0; k < kp.size(); ++k)
            if (is_finite(kp.points[k])) which.push_back(k), queries.push_back(kp.points[k]);
        if (which.empty()) return out;
        std::mt19937_64 rng = ctx.rng();
        const ModelPoints mp = model_points(
            part.cloud.points, static_cast<size_t>(points > 0 ? points : meta.preprocess.points),
            meta.features,
            normal_radius_m > 0.0 ? normal_radius_m : meta.preprocess.normal_radius_m, ctx.threads,
            rng);
        const std::vector<float> rows = net->describe(flat(mp.xyz), mp.features, flat(queries));
        const auto d = static_cast<size_t>(dim);
        for (size_t j = 0; j < which.size(); ++j)
            std::copy(rows.begin() + static_cast<std::ptrdiff_t>(j * d),
                      rows.begin() + static_cast<std::ptrdiff_t>((j + 1) * d),
                      out.data.begin() + static_cast<std::ptrdiff_t>(which[j] * d));
        return out;
    }
};

struct TorchscriptDescriptor final : LearnedDescriptor {
    explicit TorchscriptDescriptor(const Params& p)
        : LearnedDescriptor("torchscript_descriptor", p) {}
};
struct UsipDesc final : LearnedDescriptor {
    explicit UsipDesc(const Params& p) : LearnedDescriptor("usip_desc", p) {}
};

PCB_REGISTER_DESCRIPTOR("torchscript_descriptor", TorchscriptDescriptor, 1,
                        "a learned descriptor exported to TorchScript (contract "
                        "pcbench-learned/1, docs/learned.md): seeded N-point subset, normals, "
                        "keypoint positions -> the model's L2-normalised rows",
                        learned::descriptor_params(""));
PCB_REGISTER_DESCRIPTOR("usip_desc", UsipDesc, 1,
                        "the learned descriptor trained here beside usip (models/usip_desc/): "
                        "torchscript_descriptor with its model",
                        learned::descriptor_params("usip_desc/usip_desc.pt"));

}  // namespace
}  // namespace pcb
