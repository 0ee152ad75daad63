// torchscript_upsampler: a learned patch upsampler exported to TorchScript under the contract
// pcbench-learned/1 (docs/learned.md): forward(patch[B,P,3]) -> [B,rP,3] in the frame of a patch
// normalised to the unit sphere. The harness runs PU-GAN's patch protocol (docs/learned_brief.md
// §6, docs/learned.md "Upsamplers"):
//   1. the finite input points, normalised as a whole (centroid at the origin, farthest point at
//      distance 1);
//   2. a pass: floor(N / P x seeds_ratio) seeds (at least 1, at most N) by farthest point
//      sampling from a seeded random start; each patch is the P nearest points of its seed
//      (nearest first; a cloud of fewer than P points is one patch, its points in that order
//      repeated up to P); each patch normalised by its own centroid and farthest point, given to
//      the model `batch` patches at a time, its rP outputs mapped back;
//   3. a ratio above the model's r runs passes until r^passes >= ratio (PU-GAN's x16 = two x4
//      passes), each pass but the last cut by FPS to r times its input (PU-GAN keeps 4N points
//      after its first x4; the overlapping patches make about seeds_ratio x r times the input);
//   4. everything the last pass made, mapped back to the input's frame, is cut to exactly
//      round(ratio x N) points by our exact farthest point sampling (upsample_util.hpp
//      fit_to_target: first pick the first point made); a shortfall (a small seeds_ratio) is
//      counted, as are dropped non-finite input points (points_nonfinite).
// Model calls run on one thread (torchscript_runtime.hpp), the rest is sequential: the same seed
// gives the same points at any thread count. The output has coordinates only.
// `pu_net`, `mpu`, `pu_gan` and `gpu_gan` are this adapter with the committed models as defaults.
#include <algorithm>
#include <cmath>

#include "core/error.hpp"
#include "core/fps.hpp"
#include "core/knn.hpp"
#include "core/random.hpp"
#include "core/registry.hpp"
#include "methods/learned/learned_params.hpp"
#include "methods/learned/torchscript_runtime.hpp"
#include "methods/upsamplers/upsample_util.hpp"

namespace pcb {
namespace {

using namespace learned;

// Centroid (double) and farthest distance (1 when every point is at the centroid).
struct Frame {
    Vec3d centre = Vec3d::Zero();
    double scale = 1.0;
};

template <typename Get>
Frame frame_of(size_t n, Get get) {
    Frame f;
    for (size_t i = 0; i < n; ++i) f.centre += get(i).template cast<double>();
    f.centre /= static_cast<double>(n);
    double far2 = 0.0;
    for (size_t i = 0; i < n; ++i)
        far2 = std::max(far2, (get(i).template cast<double>() - f.centre).squaredNorm());
    f.scale = far2 > 0.0 ? std::sqrt(far2) : 1.0;
    return f;
}

struct LearnedUpsampler : CloudStage {
    std::string method;
    double ratio, seeds_ratio;
    int64_t patch_points, batch;
    std::shared_ptr<const Model> net;
    LearnedUpsampler(std::string name, const Params& p)
        : method(std::move(name)),
          ratio(p.real("ratio")),
          seeds_ratio(p.real("seeds_ratio")),
          patch_points(p.integer("patch_points")),
          batch(p.integer("batch")),
          net(load_model(p.str("model"), ModelKind::upsampler, method)) {}

    // One pass of the patch protocol over `pts` (the normalised shape): what the model made.
    std::vector<Vec3f> pass(const std::vector<Vec3f>& pts, size_t p, double sr,
                            std::mt19937_64& rng, Context& ctx, double& patches) const {
        const size_t n = pts.size();
        const auto want =
            static_cast<size_t>(std::floor(static_cast<double>(n) / static_cast<double>(p) * sr));
        const size_t seeds_n = n < p ? 1 : std::clamp<size_t>(want, 1, n);  // n < P: one patch
        const size_t start = uniform_index(rng, n);
        const std::vector<size_t> seeds = farthest_point_sample(pts, seeds_n, start, ctx.threads);
        const KdTree tree(pts);
        const auto r = static_cast<size_t>(net->meta().up_ratio);
        std::vector<Vec3f> out;
        out.reserve(seeds_n * r * p);
        for (size_t b0 = 0; b0 < seeds_n; b0 += static_cast<size_t>(batch)) {
            const size_t b = std::min(seeds_n - b0, static_cast<size_t>(batch));
            std::vector<float> flat(b * p * 3);
            std::vector<Frame> frames(b);
            for (size_t j = 0; j < b; ++j) {
                const std::vector<size_t> near = tree.knn(pts[seeds[b0 + j]], std::min(p, n));
                const auto at = [&](size_t i) -> const Vec3f& {
                    return pts[near[i % near.size()]];
                };
                frames[j] = frame_of(p, at);
                for (size_t i = 0; i < p; ++i) {
                    const Vec3d q = (at(i).cast<double>() - frames[j].centre) / frames[j].scale;
                    for (int d = 0; d < 3; ++d)
                        flat[(j * p + i) * 3 + d] = static_cast<float>(q[d]);
                }
            }
            const std::vector<float> y =
                net->upsample(flat, static_cast<int64_t>(b), static_cast<int64_t>(p));
            for (size_t j = 0; j < b; ++j)
                for (size_t i = 0; i < r * p; ++i) {
                    const float* v = &y[(j * r * p + i) * 3];
                    const Vec3d q(v[0], v[1], v[2]);
                    out.push_back((q * frames[j].scale + frames[j].centre).cast<float>());
                }
            patches += static_cast<double>(b);
        }
        return out;
    }

    Cloud apply(const Cloud& input, Context& ctx) const override {
        if (input.empty()) throw Error(method + ": empty input cloud");
        const Cloud in = finite_points(input);
        if (in.empty()) throw Error(method + ": no finite input point");
        if (in.size() < input.size())
            ctx.counts["points_nonfinite"] = static_cast<double>(input.size() - in.size());
        const size_t target = upsample_target(in, ratio);
        const ModelMeta& meta = net->meta();
        const auto p =
            static_cast<size_t>(patch_points > 0 ? patch_points : meta.preprocess.points);
        const double sr = seeds_ratio > 0.0 ? seeds_ratio : meta.preprocess.seeds_ratio;
        int passes = 1;
        for (double reach = static_cast<double>(meta.up_ratio); reach < ratio;
             reach *= static_cast<double>(meta.up_ratio))
            ++passes;

        const Frame shape =
            frame_of(in.size(), [&](size_t i) -> const Vec3f& { return in.points[i]; });
        std::vector<Vec3f> cur(in.size());
        for (size_t i = 0; i < in.size(); ++i)
            cur[i] = ((in.points[i].cast<double>() - shape.centre) / shape.scale).cast<float>();
        std::mt19937_64 rng = ctx.rng();
        double patches = 0.0;
        const auto r = static_cast<size_t>(meta.up_ratio);
        for (int k = 0; k < passes; ++k) {
            const size_t n_in = cur.size();
            cur = pass(cur, p, sr, rng, ctx, patches);
            // Between passes, the r n_in points PU-GAN's x16 keeps (FPS from a seeded start):
            // the overlapping patches make ~seeds_ratio x r n_in, which would compound per pass.
            if (k + 1 < passes && cur.size() > r * n_in) {
                const std::vector<size_t> keep = farthest_point_sample(
                    cur, r * n_in, uniform_index(rng, cur.size()), ctx.threads);
                std::vector<Vec3f> thinned;
                thinned.reserve(keep.size());
                for (const size_t i : keep) thinned.push_back(cur[i]);
                cur = std::move(thinned);
            }
        }

        Cloud made;
        made.points.reserve(cur.size());
        for (const Vec3f& q : cur)
            made.points.push_back((q.cast<double>() * shape.scale + shape.centre).cast<float>());
        ctx.counts["passes"] = passes;
        ctx.counts["patches"] = patches;
        return fit_to_target(std::move(made), target, ctx, method);
    }
};

struct TorchscriptUpsampler final : LearnedUpsampler {
    explicit TorchscriptUpsampler(const Params& p) : LearnedUpsampler("torchscript_upsampler", p) {}
};
struct PuNet final : LearnedUpsampler {
    explicit PuNet(const Params& p) : LearnedUpsampler("pu_net", p) {}
};
struct PuGan final : LearnedUpsampler {
    explicit PuGan(const Params& p) : LearnedUpsampler("pu_gan", p) {}
};
struct GpuGan final : LearnedUpsampler {
    explicit GpuGan(const Params& p) : LearnedUpsampler("gpu_gan", p) {}
};
struct Mpu final : LearnedUpsampler {
    explicit Mpu(const Params& p) : LearnedUpsampler("mpu", p) {}
};

PCB_REGISTER_UPSAMPLER("torchscript_upsampler", TorchscriptUpsampler, 1,
                       "a learned patch upsampler exported to TorchScript (contract "
                       "pcbench-learned/1, docs/learned.md): PU-GAN's patch protocol (FPS seeds, "
                       "kNN patches normalised to the unit sphere, the model, FPS to the target)",
                       learned::upsampler_params(""));
PCB_REGISTER_UPSAMPLER("pu_net", PuNet, 1,
                       "PU-Net (Yu et al., CVPR 2018), our PyTorch re-implementation trained here "
                       "(models/pu_net/): torchscript_upsampler with its model",
                       learned::upsampler_params("pu_net/pu_net.pt"));
PCB_REGISTER_UPSAMPLER("pu_gan", PuGan, 1,
                       "PU-GAN (Li et al., ICCV 2019), our PyTorch re-implementation trained here "
                       "(models/pu_gan/): torchscript_upsampler with its generator",
                       learned::upsampler_params("pu_gan/pu_gan.pt"));
PCB_REGISTER_UPSAMPLER("gpu_gan", GpuGan, 1,
                       "GPU-GAN (papers/001): the PU-GAN generator trained here against our "
                       "reconstruction of its graph-convolution discriminator (models/gpu_gan/): "
                       "torchscript_upsampler with its generator",
                       learned::upsampler_params("gpu_gan/gpu_gan.pt"));
PCB_REGISTER_UPSAMPLER("mpu", Mpu, 1,
                       "MPU (3PU: Wang et al., CVPR 2019), our PyTorch re-implementation of its "
                       "progressive x2 levels trained here (models/mpu/): torchscript_upsampler "
                       "with its model",
                       learned::upsampler_params("mpu/mpu.pt"));

}  // namespace
}  // namespace pcb
