// random: the baseline detector. `count` distinct finite input points drawn uniformly from the
// seed (random_subset_indices on std::mt19937_64(ctx.seed)); each gets a response drawn
// uniformly in [0, 1) from the same stream, in index order, so the fixed-count protocol's
// "strongest K" is itself a uniform random K-subset. count = 0 or count >= the number of finite
// points returns every finite point. Output sorted by source index; threads are not used.
#include <cstdint>

#include "core/error.hpp"
#include "core/random.hpp"
#include "core/registry.hpp"
#include "methods/detectors/keypoint_util.hpp"

namespace pcb {
namespace {

struct RandomKeypoints final : Detector {
    int64_t count;
    explicit RandomKeypoints(const Params& p) : count(p.integer("count")) {}

    Keypoints detect(const Cloud& input, Context& ctx) const override {
        const keypoints::FinitePart part = keypoints::finite_part(input, "random");
        const size_t n = part.cloud.size();
        const size_t k = count == 0 ? n : static_cast<size_t>(count);
        std::mt19937_64 rng = ctx.rng();
        std::vector<int64_t> indices;
        std::vector<float> response;
        for (const size_t i : random_subset_indices(n, k, rng)) {
            indices.push_back(part.source[i]);
            response.push_back(static_cast<float>(uniform01(rng)));
        }
        return keypoints::keypoints_at(input, indices, response);
    }
};

PCB_REGISTER_DETECTOR("random", RandomKeypoints, 1,
                      "seeded uniform draw of distinct input points, uniform random responses",
                      param("count", 512, at_least(0),
                            "points drawn (0 = every finite point); responses are uniform in "
                            "[0, 1), so the fixed-count protocol keeps a random subset",
                            "keypoints"));

}  // namespace
}  // namespace pcb
