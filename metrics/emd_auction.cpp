// Forward auction with epsilon scaling (Bertsekas 1988) for the Euclidean assignment problem.
//
// Every bid needs the best and second-best object for a person: min over j of c_ij + p_j
// (distance plus price). Instead of scanning all N objects, a k-d tree over the objects keeps the
// minimum price of each node; a node whose box distance plus minimum price cannot beat the
// current second best is skipped. The search is exact, so every bid is the textbook bid; prices
// only rise, and each rise updates the minima on one leaf-to-root path. The final assignment is
// certified by the dual value of the final prices, also computed through the tree.
#include <algorithm>
#include <cmath>
#include <limits>

#include "core/error.hpp"
#include "metrics/emd.hpp"

namespace pcb {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

struct Best {  // the two smallest c + p
    double f1 = kInf, f2 = kInf;
    int32_t j1 = -1;
    void offer(double f, int32_t j) {
        if (f < f2) {
            if (f < f1) {
                f2 = f1, f1 = f, j1 = j;
            } else {
                f2 = f;
            }
        }
    }
};

class PriceTree {
public:
    explicit PriceTree(const std::vector<Vec3f>& g) : n_(g.size()), leaf_of_(g.size()) {
        pts_.reserve(n_);
        for (const auto& p : g) pts_.push_back(p.cast<double>());
        order_.resize(n_);
        for (size_t i = 0; i < n_; ++i) order_[i] = static_cast<int32_t>(i);
        nodes_.reserve(2 * n_ / kLeaf + 2);
        build(0, static_cast<int32_t>(n_), -1);
    }

    void raise(int32_t j, const std::vector<double>& price) {
        for (int32_t v = leaf_of_[j]; v >= 0; v = nodes_[v].parent) {
            Node& nd = nodes_[v];
            double m = kInf;
            if (nd.left < 0) {
                for (int32_t k = nd.begin; k < nd.end; ++k) m = std::min(m, price[order_[k]]);
            } else {
                m = std::min(nodes_[nd.left].min_price, nodes_[nd.right].min_price);
            }
            if (m == nd.min_price) break;  // nothing above changes
            nd.min_price = m;
        }
    }

    void reset_prices(const std::vector<double>& price) {
        for (auto it = nodes_.rbegin(); it != nodes_.rend(); ++it) {  // children after parents
            Node& nd = *it;
            double m = kInf;
            if (nd.left < 0) {
                for (int32_t k = nd.begin; k < nd.end; ++k) m = std::min(m, price[order_[k]]);
            } else {
                m = std::min(nodes_[nd.left].min_price, nodes_[nd.right].min_price);
            }
            nd.min_price = m;
        }
    }

    Best best_two(const Vec3d& q, const std::vector<double>& price) const {
        Best b;
        int32_t stack[128];
        int top = 0;
        stack[top++] = 0;
        while (top > 0) {
            const Node& nd = nodes_[stack[--top]];
            if (std::sqrt(nd.box.squaredExteriorDistance(q)) + nd.min_price >= b.f2) continue;
            if (nd.left < 0) {
                for (int32_t k = nd.begin; k < nd.end; ++k) {
                    const int32_t j = order_[k];
                    b.offer((pts_[j] - q).norm() + price[j], j);
                }
                continue;
            }
            const Node& l = nodes_[nd.left];
            const Node& r = nodes_[nd.right];
            const double fl = std::sqrt(l.box.squaredExteriorDistance(q)) + l.min_price;
            const double fr = std::sqrt(r.box.squaredExteriorDistance(q)) + r.min_price;
            if (fl < fr) {
                stack[top++] = nd.right, stack[top++] = nd.left;
            } else {
                stack[top++] = nd.left, stack[top++] = nd.right;
            }
        }
        if (n_ == 1) b.f2 = b.f1;
        return b;
    }

private:
    static constexpr int32_t kLeaf = 8;
    struct Node {
        Eigen::AlignedBox3d box;
        double min_price = 0;
        int32_t left = -1, right = -1, parent = -1, begin = 0, end = 0;
    };

    int32_t build(int32_t begin, int32_t end, int32_t parent) {
        const auto v = static_cast<int32_t>(nodes_.size());
        nodes_.emplace_back();
        nodes_[v].parent = parent;
        Eigen::AlignedBox3d box;
        for (int32_t k = begin; k < end; ++k) box.extend(pts_[order_[k]]);
        nodes_[v].box = box;
        if (end - begin <= kLeaf) {
            nodes_[v].begin = begin, nodes_[v].end = end;
            for (int32_t k = begin; k < end; ++k) leaf_of_[order_[k]] = v;
            return v;
        }
        int axis = 0;
        box.sizes().maxCoeff(&axis);
        const int32_t mid = begin + (end - begin) / 2;
        std::nth_element(order_.begin() + begin, order_.begin() + mid, order_.begin() + end,
                         [&](int32_t a, int32_t b) {
                             return pts_[a][axis] < pts_[b][axis] ||
                                    (pts_[a][axis] == pts_[b][axis] && a < b);
                         });
        const int32_t left = build(begin, mid, v);
        const int32_t right = build(mid, end, v);
        nodes_[v].left = left, nodes_[v].right = right;
        return v;
    }

    size_t n_;
    std::vector<Vec3d> pts_;
    std::vector<int32_t> order_, leaf_of_;
    std::vector<Node> nodes_;
};

}  // namespace

EmdResult emd_auction(const std::vector<Vec3f>& p, const std::vector<Vec3f>& g, double gap_rel) {
    if (p.empty() || g.empty()) throw Error("emd: empty point set");
    if (p.size() != g.size())
        throw Error("emd: the sets differ in size (" + std::to_string(p.size()) + " vs " +
                    std::to_string(g.size()) + "); set the metric's resample parameter");
    const size_t n = p.size();
    PriceTree tree(g);
    std::vector<double> price(n, 0.0);
    tree.reset_prices(price);
    std::vector<int32_t> owner(n, -1), assigned(n, -1), queue;
    auto cost = [&](size_t i, size_t j) {
        return (p[i].cast<double>() - g[j].cast<double>()).norm();
    };
    EmdResult res;
    // Start epsilon at the scale of the nearest-neighbour costs; shrink by 6 per phase.
    double eps = 0;
    for (size_t i = 0; i < n; ++i)
        eps = std::max(eps, tree.best_two(p[i].cast<double>(), price).f1);
    eps = std::max(eps, 1e-12);
    while (true) {
        ++res.phases;
        std::fill(owner.begin(), owner.end(), -1);
        queue.resize(n);
        for (size_t i = 0; i < n; ++i) queue[i] = static_cast<int32_t>(n - 1 - i);
        while (!queue.empty()) {
            const int32_t i = queue.back();
            queue.pop_back();
            const Best b = tree.best_two(p[i].cast<double>(), price);
            price[b.j1] += (b.f2 - b.f1) + eps;  // the bid: gap to the second best + eps
            tree.raise(b.j1, price);
            ++res.bids;
            if (owner[b.j1] >= 0) {
                assigned[owner[b.j1]] = -1;
                queue.push_back(owner[b.j1]);
            }
            owner[b.j1] = i;
            assigned[i] = b.j1;
        }
        double total = 0;
        for (size_t i = 0; i < n; ++i) total += cost(i, assigned[i]);
        res.emd = total / static_cast<double>(n);
        // epsilon-complementary slackness bounds the gap of the mean by eps.
        if (eps <= gap_rel * res.emd || eps < 1e-15) break;
        eps = std::max(eps / 6.0, 0.9 * gap_rel * res.emd);
    }
    // Certificate: -(sum_j p_j + sum_i max_j(-c_ij - p_j)) <= optimal total cost.
    double lower = 0;
    for (double x : price) lower -= x;
    for (size_t i = 0; i < n; ++i) lower += tree.best_two(p[i].cast<double>(), price).f1;
    res.gap = std::max(0.0, res.emd - lower / static_cast<double>(n));
    res.assignment = assigned;
    return res;
}

}  // namespace pcb
