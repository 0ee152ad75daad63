#include "core/fps.hpp"

#include <algorithm>
#include <cmath>
#include <condition_variable>
#include <limits>
#include <mutex>
#include <thread>

#include "core/error.hpp"

namespace pcb {

namespace {

struct Best {
    double d = -1.0;
    size_t i = std::numeric_limits<size_t>::max();
};

// Positions in double, structure of arrays: the update loop is one pass over four arrays.
struct Soa {
    std::vector<double> x, y, z;
    explicit Soa(const std::vector<Vec3f>& p) : x(p.size()), y(p.size()), z(p.size()) {
        for (size_t i = 0; i < p.size(); ++i) x[i] = p[i].x(), y[i] = p[i].y(), z[i] = p[i].z();
    }
};

// Lowers dist[lo, hi) by the new pick q and returns the farthest unpicked point of the range
// (lowest index on ties). Picked points hold -1.
Best update(const Soa& s, std::vector<double>& dist, size_t q, size_t lo, size_t hi) {
    const double qx = s.x[q], qy = s.y[q], qz = s.z[q];
    Best b;
    for (size_t i = lo; i < hi; ++i) {
        double di = dist[i];
        if (di < 0.0) continue;
        const double dx = s.x[i] - qx, dy = s.y[i] - qy, dz = s.z[i] - qz;
        const double dd = dx * dx + dy * dy + dz * dz;
        if (dd < di) dist[i] = di = dd;
        if (di > b.d) b.d = di, b.i = i;  // strict: the first (lowest) index wins a tie
    }
    return b;
}

// Reusable barrier for a fixed number of threads (C++17 has no std::barrier).
class Barrier {
public:
    explicit Barrier(int n) : n_(n) {}
    void wait() {
        std::unique_lock<std::mutex> lock(m_);
        const uint64_t gen = gen_;
        if (++count_ == n_) {
            count_ = 0;
            ++gen_;
            cv_.notify_all();
        } else {
            cv_.wait(lock, [&] { return gen_ != gen; });
        }
    }

private:
    std::mutex m_;
    std::condition_variable cv_;
    int n_, count_ = 0;
    uint64_t gen_ = 0;
};

// Below this many points per thread a step's work is smaller than the cost of synchronising.
constexpr size_t kMinPointsPerThread = 32768;
// The linear algorithm: one pass over all points per pick, split over threads. Used for very few
// picks, where building the tree costs more than the passes.
void sample_linear(const std::vector<Vec3f>& points, size_t n, int threads,
                   std::vector<size_t>& out) {
    const size_t N = points.size();
    const Soa s(points);
    std::vector<double> dist(N, std::numeric_limits<double>::infinity());
    dist[out.back()] = -1.0;
    const size_t T = std::max<size_t>(
        1, std::min<size_t>(static_cast<size_t>(std::max(threads, 1)), N / kMinPointsPerThread));
    if (T == 1) {
        while (out.size() < n) {
            const Best b = update(s, dist, out.back(), 0, N);
            dist[b.i] = -1.0;
            out.push_back(b.i);
        }
        return;
    }
    // Threaded: every thread updates its own contiguous range; the main thread merges the ranges'
    // winners in range order with the same tie rule, so the picks equal the serial ones.
    std::vector<Best> best(T);
    Barrier start(static_cast<int>(T)), done(static_cast<int>(T));
    bool finished = false;
    auto range = [&](size_t t) { return std::make_pair(N * t / T, N * (t + 1) / T); };
    auto worker = [&](size_t t) {
        const auto [lo, hi] = range(t);
        for (;;) {
            start.wait();
            if (finished) return;
            best[t] = update(s, dist, out.back(), lo, hi);
            done.wait();
        }
    };
    std::vector<std::thread> pool;
    for (size_t t = 1; t < T; ++t) pool.emplace_back(worker, t);
    const auto [lo0, hi0] = range(0);
    while (out.size() < n) {
        start.wait();
        best[0] = update(s, dist, out.back(), lo0, hi0);
        done.wait();
        Best b;
        for (const Best& x : best)
            if (x.d > b.d) b = x;
        dist[b.i] = -1.0;
        out.push_back(b.i);
    }
    finished = true;
    start.wait();
    for (auto& th : pool) th.join();
}

bool finite(const Vec3f& p) {
    return std::isfinite(p.x()) && std::isfinite(p.y()) && std::isfinite(p.z());
}

// Kd-tree over the finite points (after QuickFPS, Han et al. 2023): each node keeps its bounding
// box and its best unpicked point. A pick q lowers only points closer to q than their distance,
// so a node is skipped when its box is at least as far from q as its largest distance (rounding
// is monotone: no point in the box computes a smaller distance than the box). A point with a
// non-finite coordinate never changes distance (its dd is inf or NaN, never < anything), so those
// stay out of the tree at +inf and are picked in index order when they win.
class PickTree {
public:
    explicit PickTree(const std::vector<Vec3f>& points) {
        std::vector<Rec> recs;
        for (size_t i = 0; i < points.size(); ++i) {
            if (finite(points[i]))
                recs.push_back({{points[i].x(), points[i].y(), points[i].z()}, i});
            else
                nonfinite_.push_back(i);
        }
        index_.resize(recs.size());
        if (!recs.empty()) {
            nodes_.emplace_back();
            build(recs, 0, 0, recs.size());
        }
        const size_t M = recs.size();
        x_.resize(M), y_.resize(M), z_.resize(M);
        for (size_t s = 0; s < M; ++s)
            x_[s] = recs[s].p[0], y_[s] = recs[s].p[1], z_[s] = recs[s].p[2];
        dist_.assign(M, std::numeric_limits<double>::infinity());
    }

    void pick_start(size_t i) {
        const auto nf = std::find(nonfinite_.begin(), nonfinite_.end(), i);
        if (nf != nonfinite_.end())
            nonfinite_.erase(nf);
        else
            pick_slot(size_t(std::find(index_.begin(), index_.end(), i) - index_.begin()));
    }

    // Picks the farthest unpicked point (the lowest index on ties) and returns its index.
    size_t pick_next() {
        const Best b = nodes_.empty() ? Best{} : nodes_[0].best;  // b.i: a slot
        if (next_ < nonfinite_.size() &&
            (b.d < std::numeric_limits<double>::infinity() || nonfinite_[next_] < index_[b.i]))
            return nonfinite_[next_++];
        pick_slot(b.i);
        return index_[b.i];
    }

private:
    static constexpr size_t kLeafSize = 32;
    struct Rec {  // a finite point while the tree is built
        float p[3];
        size_t i;
    };
    struct Node {
        float lo[3], hi[3];
        size_t begin, end, left = 0;  // slots [begin, end); left == 0: a leaf, else right = left+1
        Best best;                    // best.i: a slot
    };

    void pick_slot(size_t s) {
        dist_[s] = -1.0;
        lower(0, s, x_[s], y_[s], z_[s]);
    }

    // Larger distance first, then the lower index; a tie at -1 (all picked) needs no order.
    Best better(const Best& a, const Best& b) const {
        return a.d > b.d || (a.d == b.d && a.d >= 0.0 && index_[a.i] < index_[b.i]) ? a : b;
    }

    // Splits recs[begin, end) at the median of its box's longest axis; a leaf's points are kept
    // in index order, so the first of its farthest points is the lowest-index one.
    void build(std::vector<Rec>& recs, size_t node, size_t begin, size_t end) {
        Node nd;
        nd.begin = begin, nd.end = end;
        for (int a = 0; a < 3; ++a) nd.lo[a] = nd.hi[a] = recs[begin].p[a];
        for (size_t s = begin; s < end; ++s)
            for (int a = 0; a < 3; ++a)
                nd.lo[a] = std::min(nd.lo[a], recs[s].p[a]),
                nd.hi[a] = std::max(nd.hi[a], recs[s].p[a]);
        const auto first = recs.begin() + begin, last = recs.begin() + end;
        if (end - begin <= kLeafSize) {
            std::sort(first, last, [](const Rec& u, const Rec& v) { return u.i < v.i; });
            for (size_t s = begin; s < end; ++s) index_[s] = recs[s].i;
            nd.best = {std::numeric_limits<double>::infinity(), begin};
        } else {
            int axis = 0;
            for (int a = 1; a < 3; ++a)
                if (nd.hi[a] - nd.lo[a] > nd.hi[axis] - nd.lo[axis]) axis = a;
            const size_t mid = begin + (end - begin) / 2;
            std::nth_element(first, recs.begin() + mid, last,
                             [axis](const Rec& u, const Rec& v) { return u.p[axis] < v.p[axis]; });
            nd.left = nodes_.size();
            nodes_.resize(nodes_.size() + 2);
            build(recs, nd.left, begin, mid);
            build(recs, nd.left + 1, mid, end);
            nd.best = pick_better(nd.left);
        }
        nodes_[node] = nd;
    }

    Best pick_better(size_t left) const { return better(nodes_[left].best, nodes_[left + 1].best); }

    // Lowers the distances below `node` by the pick at slot q. The node holding q is always
    // visited, so q's -1 reaches the root.
    void lower(size_t node, size_t q, double qx, double qy, double qz) {
        Node& nd = nodes_[node];
        if (q < nd.begin || q >= nd.end) {
            const double gx = std::max({nd.lo[0] - qx, qx - nd.hi[0], 0.0});
            const double gy = std::max({nd.lo[1] - qy, qy - nd.hi[1], 0.0});
            const double gz = std::max({nd.lo[2] - qz, qz - nd.hi[2], 0.0});
            if (gx * gx + gy * gy + gz * gz >= nd.best.d) return;
        }
        if (nd.left == 0) {
            Best b;
            for (size_t s = nd.begin; s < nd.end; ++s) {
                double di = dist_[s];
                if (di < 0.0) continue;
                const double dx = double(x_[s]) - qx, dy = double(y_[s]) - qy,
                             dz = double(z_[s]) - qz;
                const double dd = dx * dx + dy * dy + dz * dz;
                if (dd < di) dist_[s] = di = dd;
                if (di > b.d) b.d = di, b.i = s;  // strict: the lowest index wins a tie
            }
            nd.best = b;
            return;
        }
        lower(nd.left, q, qx, qy, qz);
        lower(nd.left + 1, q, qx, qy, qz);
        nd.best = pick_better(nd.left);
    }

    std::vector<float> x_, y_, z_;   // finite points in tree (slot) order
    std::vector<size_t> index_;      // slot -> original index
    std::vector<double> dist_;       // slot -> squared distance to the picked set, -1 once picked
    std::vector<size_t> nonfinite_;  // original indices, ascending; from next_ on unpicked
    size_t next_ = 0;
    std::vector<Node> nodes_;
};

// Below this many picks the linear passes beat building the tree.
constexpr size_t kMinTreePicks = 32;

}  // namespace

std::vector<size_t> farthest_point_sample(const std::vector<Vec3f>& points, size_t n,
                                          size_t start_index, int threads) {
    const size_t N = points.size();
    if (n > N)
        throw Error("farthest_point_sample: asked for " + std::to_string(n) + " of " +
                    std::to_string(N) + " points");
    std::vector<size_t> out;
    if (n == 0) return out;
    if (start_index >= N)
        throw Error("farthest_point_sample: start index " + std::to_string(start_index) +
                    " out of range (" + std::to_string(N) + " points)");
    out.reserve(n);
    out.push_back(start_index);
    if (n < kMinTreePicks) {
        sample_linear(points, n, threads, out);
        return out;
    }
    PickTree tree(points);
    tree.pick_start(start_index);
    while (out.size() < n) out.push_back(tree.pick_next());
    return out;
}

}  // namespace pcb
