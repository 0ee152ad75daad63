#include "core/knn.hpp"

#include <algorithm>
#include <memory>
#include <nanoflann.hpp>
#include <thread>

constexpr size_t kLeafSize = 10;

#include "core/error.hpp"
#include "core/parallel.hpp"

namespace pcb {

namespace {
struct PointsAdaptor {
    const std::vector<Vec3f>& pts;
    size_t kdtree_get_point_count() const { return pts.size(); }
    float kdtree_get_pt(size_t i, size_t dim) const { return pts[i][static_cast<int>(dim)]; }
    template <class Box>
    bool kdtree_get_bbox(Box&) const {
        return false;
    }
};
using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, PointsAdaptor>,
                                                 PointsAdaptor, 3, size_t>;

// Spreads the low 21 bits of x so that two zero bits separate each (for 63-bit Morton codes).
uint64_t spread_bits(uint64_t x) {
    x &= 0x1fffff;
    x = (x | x << 32) & 0x1f00000000ffffULL;
    x = (x | x << 16) & 0x1f0000ff0000ffULL;
    x = (x | x << 8) & 0x100f00f00f00f00fULL;
    x = (x | x << 4) & 0x10c30c30c30c30c3ULL;
    x = (x | x << 2) & 0x1249249249249249ULL;
    return x;
}

constexpr int kTopBits = 16;  // bucket bits of morton_order's first pass

// Indices of pts along a Morton curve (ties by index: deterministic).
std::vector<uint32_t> morton_order(const std::vector<Vec3f>& pts) {
    Eigen::AlignedBox3f box;
    for (const auto& p : pts) box.extend(p);
    const Vec3f lo = box.min();
    const float extent = std::max(box.sizes().maxCoeff(), 1e-30f);
    const float scale = 2097151.0f / extent;
    const size_t n = pts.size();
    std::unique_ptr<uint64_t[]> code(new uint64_t[n]);
    std::vector<uint32_t> count((size_t{1} << kTopBits) + 1, 0);
    for (size_t i = 0; i < n; ++i) {
        const Vec3f q = ((pts[i] - lo) * scale).cwiseMax(0.f).cwiseMin(2097151.f);
        code[i] = spread_bits(static_cast<uint64_t>(q.x())) |
                  spread_bits(static_cast<uint64_t>(q.y())) << 1 |
                  spread_bits(static_cast<uint64_t>(q.z())) << 2;
        ++count[(code[i] >> (63 - kTopBits)) + 1];
    }
    // The (code, index) pairs are distinct, so any sort gives the one order: one counting pass on
    // the top kTopBits bits of the code (index order kept), then std::sort within each bucket
    // (about 2x faster than one std::sort; a 16-bit LSD radix sort was 3x slower: cache misses).
    for (size_t b = 1; b < count.size(); ++b) count[b] += count[b - 1];
    std::unique_ptr<std::pair<uint64_t, uint32_t>[]> keyed(new std::pair<uint64_t, uint32_t>[n]);
    std::vector<uint32_t> next(count.begin(), count.end() - 1);
    for (size_t i = 0; i < n; ++i)
        keyed[next[code[i] >> (63 - kTopBits)]++] = {code[i], static_cast<uint32_t>(i)};
    for (size_t b = 0; b + 1 < count.size(); ++b)
        if (count[b + 1] - count[b] > 1) std::sort(&keyed[count[b]], &keyed[count[b + 1]]);
    std::vector<uint32_t> order(n);
    for (size_t i = 0; i < n; ++i) order[i] = keyed[i].second;
    return order;
}

// k = 1 result set that starts from a known candidate: its distance bounds the search from the
// first node, so a good hint (the previous query's answer) prunes most of the tree.
struct NearestFrom {
    float best_sq;
    size_t best;
    bool addPoint(float sq, size_t i) {
        if (sq < best_sq) best_sq = sq, best = i;
        return true;
    }
    float worstDist() const { return best_sq; }
    bool full() const { return true; }
};

}  // namespace

// nanoflann indexes a Morton-ordered copy of the points, so the points of a leaf sit together in
// memory (queries ~2x faster on a million unordered points than on the caller's order).
struct KdTree::Impl {
    std::vector<uint32_t> perm;  // sorted index -> caller's index (declared before `sorted`)
    std::vector<uint32_t> rank;  // caller's index -> sorted index
    std::vector<Vec3f> sorted;
    PointsAdaptor adaptor;
    Tree tree;
    explicit Impl(const std::vector<Vec3f>& pts)
        : perm(morton_order(pts)),
          rank(pts.size()),
          sorted(pts.size()),
          adaptor{sorted},
          // nanoflann 1.4 builds in its constructor unless told not to: `sorted` is not filled
          // yet at that point, so skip it and build once below.
          tree(3, adaptor,
               nanoflann::KDTreeSingleIndexAdaptorParams(
                   kLeafSize, nanoflann::KDTreeSingleIndexAdaptorFlags::SkipInitialBuildIndex)) {
        for (size_t i = 0; i < pts.size(); ++i) {
            sorted[i] = pts[perm[i]];
            rank[perm[i]] = static_cast<uint32_t>(i);
        }
        tree.buildIndex();
    }
};

KdTree::KdTree(const std::vector<Vec3f>& points) : points_(points) {
    if (points.empty()) throw Error("KdTree: cannot index an empty point set");
    impl_ = std::make_unique<Impl>(points);
}
KdTree::~KdTree() = default;

size_t KdTree::nearest(const Vec3f& q) const {
    size_t index = 0;
    float sq_dist = 0.f;
    impl_->tree.knnSearch(q.data(), 1, &index, &sq_dist);
    return impl_->perm[index];
}

size_t KdTree::nearest_from(const Vec3f& q, size_t hint) const {
    const size_t s = impl_->rank[hint];
    NearestFrom result{(impl_->sorted[s] - q).squaredNorm(), s};
    impl_->tree.findNeighbors(result, q.data(), nanoflann::SearchParams());
    return impl_->perm[result.best];
}

std::vector<size_t> KdTree::knn(const Vec3f& q, size_t k) const {
    k = std::min(k, points_.size());
    std::vector<size_t> index(k);
    std::vector<float> sq_dist(k);
    const size_t found = impl_->tree.knnSearch(q.data(), k, index.data(), sq_dist.data());
    index.resize(found);
    for (auto& i : index) i = impl_->perm[i];
    return index;
}

std::vector<size_t> KdTree::within(const Vec3f& q, double r) const {
    // nanoflann compares float squared distances with '<': search a little wider, decide in double.
    const float search_sq = static_cast<float>(r * r * (1.0 + 1e-5) + 1e-30);
    std::vector<std::pair<size_t, float>> found;
    impl_->tree.radiusSearch(q.data(), search_sq, found, nanoflann::SearchParams(32, 0.f, false));
    std::vector<size_t> out;
    out.reserve(found.size());
    const Vec3d qd = q.cast<double>();
    for (const auto& f : found) {
        const size_t i = impl_->perm[f.first];
        if ((points_[i].cast<double>() - qd).norm() <= r) out.push_back(i);
    }
    std::sort(out.begin(), out.end());
    return out;
}

const std::vector<uint32_t>& KdTree::curve_order() const { return impl_->perm; }

std::vector<double> nn_distances(const std::vector<Vec3f>& queries, const KdTree& target,
                                 int threads, const KdTree* queries_tree) {
    std::vector<double> out(queries.size());
    // Queries along a Morton curve: consecutive ones share tree nodes (cache) and each starts
    // from the previous answer, a tight first bound. Only the visiting order changes.
    const size_t n = queries.size();
    const int parts = threads_for(n, threads, 1024);
    if (queries_tree) {
        // Read the queries from their tree's sorted copy and keep answers as the target tree's
        // sorted indices: the same searches as nearest_from on the same floats (so the same
        // answers and distances), without random reads of either input or the index maps.
        const KdTree::Impl& t = *target.impl_;
        const std::vector<Vec3f>& qs = queries_tree->impl_->sorted;
        const std::vector<uint32_t>& order = queries_tree->impl_->perm;
        auto work = [&](size_t begin, size_t end, size_t) {
            size_t s = begin < end ? t.rank[target.nearest(qs[begin])] : 0;
            for (size_t k = begin; k < end; ++k) {
                const Vec3f& q = qs[k];
                NearestFrom result{(t.sorted[s] - q).squaredNorm(), s};
                t.tree.findNeighbors(result, q.data(), nanoflann::SearchParams());
                s = result.best;
                out[order[k]] = (q.cast<double>() - t.sorted[s].cast<double>()).norm();
            }
        };
        parallel_ranges(n, parts, work);
        return out;
    }
    const std::vector<uint32_t> order = morton_order(queries);
    auto work = [&](size_t begin, size_t end, size_t) {
        size_t j = begin < end ? target.nearest(queries[order[begin]]) : 0;
        for (size_t k = begin; k < end; ++k) {
            const uint32_t i = order[k];
            j = target.nearest_from(queries[i], j);
            out[i] = (queries[i].cast<double>() - target.point(j).cast<double>()).norm();
        }
    };
    parallel_ranges(n, parts, work);
    return out;
}

}  // namespace pcb
