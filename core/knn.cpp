#include "core/knn.hpp"

#include <algorithm>
#include <nanoflann.hpp>
#include <thread>

#include "core/error.hpp"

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
}  // namespace

struct KdTree::Impl {
    PointsAdaptor adaptor;
    Tree tree;
    explicit Impl(const std::vector<Vec3f>& pts)
        : adaptor{pts}, tree(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(10)) {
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
    return index;
}

std::vector<size_t> KdTree::knn(const Vec3f& q, size_t k) const {
    k = std::min(k, points_.size());
    std::vector<size_t> index(k);
    std::vector<float> sq_dist(k);
    const size_t found = impl_->tree.knnSearch(q.data(), k, index.data(), sq_dist.data());
    index.resize(found);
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
    for (const auto& f : found)
        if ((points_[f.first].cast<double>() - qd).norm() <= r) out.push_back(f.first);
    std::sort(out.begin(), out.end());
    return out;
}

std::vector<double> nn_distances(const std::vector<Vec3f>& queries, const KdTree& target,
                                 int threads) {
    std::vector<double> out(queries.size());
    auto work = [&](size_t begin, size_t end) {
        for (size_t i = begin; i < end; ++i) {
            const size_t j = target.nearest(queries[i]);
            out[i] = (queries[i].cast<double>() - target.point(j).cast<double>()).norm();
        }
    };
    const size_t n = queries.size();
    const size_t t = std::max<size_t>(1, std::min<size_t>(threads, n / 1024 + 1));
    if (t == 1) {
        work(0, n);
        return out;
    }
    std::vector<std::thread> pool;
    for (size_t k = 0; k < t; ++k) pool.emplace_back(work, n * k / t, n * (k + 1) / t);
    for (auto& th : pool) th.join();
    return out;
}

}  // namespace pcb
