// ransac_pcl_prerejective: PCL 1.13's SampleConsensusPrerejective (Buch et al., ICRA 2013) on the
// source and target keypoints and their features, the peer of `ransac`. PCL finds its own
// correspondences: for each sampled source keypoint, one of its `correspondence_randomness`
// nearest target features (FLANN exact k-d tree; 1 = the 1-NN of the protocol); samples whose
// edge lengths differ by more than 1 - similarity_threshold are rejected before the fit; a
// hypothesis is kept when its inlier fraction (source keypoints with a target keypoint within
// inlier_threshold_m) reaches inlier_fraction and its mean squared inlier error is the lowest.
// PCL has no early stop: every run tries max_iterations samples, reported as ransac_iterations.
// `correspondences` and `inliers` are those of our 1-NN matching (as `ransac`, no mutual or ratio
// test) under the returned T, so the peers report comparable counts.
//
// Features go to PCL as pcl::Histogram<N>, zero-padded to the next of N = 64, 352, 2048
// (padding keeps Euclidean distances); longer descriptors are refused. PCL's default point
// representation of Histogram<N> would read only 3 floats, so the feature tree gets one of N.
//
// Determinism: PCL draws with std::rand(), process-wide. The adapter calls std::srand(seed)
// right before align() under a process-wide mutex, so concurrent runs of this peer in one
// process do not interleave; any other std::rand() user in another thread still breaks
// reproducibility. Single-threaded, so independent of ctx.threads.

// GCC 12 reports -Warray-bounds false positives in Eigen's SSE loads inlined from PCL's
// registration templates (xmmintrin.h); silenced for PCL's headers only.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Warray-bounds"
#include <pcl/registration/sample_consensus_prerejective.h>

#include <pcl/kdtree/impl/kdtree_flann.hpp>
#pragma GCC diagnostic pop

#include <algorithm>
#include <cstdlib>
#include <mutex>
#include <string>

#include "core/error.hpp"
#include "core/registry.hpp"
#include "kernels/ransac/ransac.hpp"

namespace pcb {
namespace {

template <int N>
class HistogramRepresentation final : public pcl::PointRepresentation<pcl::Histogram<N>> {
public:
    HistogramRepresentation() { this->nr_dimensions_ = N; }
    void copyToFloatArray(const pcl::Histogram<N>& p, float* out) const override {
        std::copy(p.histogram, p.histogram + N, out);
    }
};

template <int N>
class Prerejective final
    : public pcl::SampleConsensusPrerejective<pcl::PointXYZ, pcl::PointXYZ, pcl::Histogram<N>> {
public:
    Prerejective() {  // before setTargetFeatures, which builds the tree
        this->feature_tree_->setPointRepresentation(
            std::make_shared<const HistogramRepresentation<N>>());
    }
};

template <int N>
typename pcl::PointCloud<pcl::Histogram<N>>::Ptr to_histograms(const Features& f) {
    auto out = std::make_shared<pcl::PointCloud<pcl::Histogram<N>>>();
    out->resize(f.size());
    for (size_t i = 0; i < f.size(); ++i) {
        float* h = (*out)[i].histogram;
        std::fill(h, h + N, 0.0f);
        std::copy(f.row(i), f.row(i) + f.dim, h);
    }
    return out;
}

pcl::PointCloud<pcl::PointXYZ>::Ptr to_xyz(const std::vector<Vec3f>& points) {
    auto out = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
    for (const auto& p : points) out->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
    return out;
}

// The parameters, every member set by RansacPclPrerejective's constructor (the schema holds the
// defaults).
struct Config {
    int max_iterations;
    double inlier_threshold_m, similarity_threshold, inlier_fraction;
    int correspondence_randomness;
};

// Returns {converged, T}.
template <int N>
std::pair<bool, Pose> run_prerejective(const View& source, const View& target, const Config& c,
                                       uint64_t seed) {
    Prerejective<N> align;
    align.setInputSource(to_xyz(source.keypoints->points));
    align.setSourceFeatures(to_histograms<N>(*source.features));
    align.setInputTarget(to_xyz(target.keypoints->points));
    align.setTargetFeatures(to_histograms<N>(*target.features));
    align.setMaximumIterations(c.max_iterations);
    align.setNumberOfSamples(3);
    align.setCorrespondenceRandomness(c.correspondence_randomness);
    align.setSimilarityThreshold(static_cast<float>(c.similarity_threshold));
    align.setMaxCorrespondenceDistance(c.inlier_threshold_m);
    align.setInlierFraction(static_cast<float>(c.inlier_fraction));
    pcl::PointCloud<pcl::PointXYZ> aligned;
    {
        static std::mutex pcl_rand;
        const std::lock_guard<std::mutex> lock(pcl_rand);
        std::srand(static_cast<unsigned>(seed ^ (seed >> 32)));
        align.align(aligned);
    }
    Pose T = Pose::Identity();
    T.matrix() = align.getFinalTransformation().template cast<double>();
    return {align.hasConverged(), T};
}

struct RansacPclPrerejective final : Aligner {
    Config c;
    explicit RansacPclPrerejective(const Params& p) {
        c.max_iterations = static_cast<int>(p.integer("max_iterations"));
        c.inlier_threshold_m = p.real("inlier_threshold_m");
        c.similarity_threshold = p.real("similarity_threshold");
        c.inlier_fraction = p.real("inlier_fraction");
        c.correspondence_randomness = static_cast<int>(p.integer("correspondence_randomness"));
    }

    Alignment align(const View& source, const View& target, const Pose& initial,
                    Context& ctx) const override {
        const auto pairs =
            ransac::matched_pairs(source, target, {}, ctx.threads, "ransac_pcl_prerejective");
        Alignment a;
        a.correspondences = static_cast<int64_t>(pairs.matches.size());
        a.T_target_source = initial;
        a.converged = false;
        if (source.keypoints->size() < 3 || target.keypoints->size() < 3) return a;
        const int dim = source.features->dim;
        std::pair<bool, Pose> r;
        if (dim <= 64)
            r = run_prerejective<64>(source, target, c, ctx.seed);
        else if (dim <= 352)
            r = run_prerejective<352>(source, target, c, ctx.seed);
        else if (dim <= 2048)
            r = run_prerejective<2048>(source, target, c, ctx.seed);
        else
            throw Error("ransac_pcl_prerejective: descriptors of dim " + std::to_string(dim) +
                        " exceed the supported 2048");
        a.ransac_iterations = c.max_iterations;
        if (!r.first) return a;
        a.T_target_source = r.second;
        a.inliers =
            ransac::count_inliers(pairs.src, pairs.dst, a.T_target_source, c.inlier_threshold_m);
        a.converged = true;
        return a;
    }
};

PCB_REGISTER_ALIGNER(
    "ransac_pcl_prerejective", RansacPclPrerejective, 1,
    "PCL SampleConsensusPrerejective on keypoints and features (peer of ransac), seeded srand",
    param("max_iterations", 10000, in_range(1, 2147483647), "samples tried (all of them)",
          "trials"),
    param("inlier_threshold_m", 1.0, positive(),
          "PCL max correspondence distance: inlier iff the nearest target keypoint is closer", "m"),
    param("similarity_threshold", 0.9, in_range(0.0, 0.999999),
          "polygon prerejection: edge-length ratios below this reject the sample"),
    param("inlier_fraction", 0.25, in_range(0.0, 1.0),
          "a hypothesis needs this share of source keypoints as inliers"),
    param("correspondence_randomness", 1, at_least(1),
          "pick among this many nearest target features (1 = the 1-NN)", "features"));

}  // namespace
}  // namespace pcb
