// The fast GNG network (gng.hpp): Fritzke's (1995) algorithm with Fišer et al.'s (2013) grid,
// lazy error decay and max-error heap. Edge ages live in a pool; each neuron keeps its
// (neighbour, edge) links.
#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <random>
#include <string>

#include "core/error.hpp"
#include "core/random.hpp"
#include "kernels/gng/gng.hpp"
#include "kernels/gng/gng_grid.hpp"
#include "kernels/gng/gng_heap.hpp"
#include "kernels/gng/gng_links.hpp"
#include "kernels/gng/gng_modulo.hpp"

namespace pcb {

using gng_detail::ExactModulo;
using gng_detail::GngGrid;
using gng_detail::Link;
using gng_detail::LinkList;
using gng_detail::MaxErrorHeap;

void GngConfig::check() const {
    auto need = [](bool ok, const char* what) {
        if (!ok) throw Error(std::string("gng: ") + what);
    };
    need(neurons >= 2 && neurons <= (int64_t{1} << 31), "neurons must be in [2, 2^31]");
    need(lambda >= 1, "lambda must be >= 1");
    need(eps_b >= 0.0 && eps_b <= 1.0, "eps_b must be in [0, 1]");
    need(eps_n >= 0.0 && eps_n <= 1.0, "eps_n must be in [0, 1]");
    need(max_age >= 1, "max_age must be >= 1");
    need(alpha >= 0.0 && alpha <= 1.0, "alpha must be in [0, 1]");
    need(beta >= 0.0 && beta < 1.0, "beta must be in [0, 1)");
    need(max_signals >= 0, "max_signals must be >= 0");
}

uint64_t GngConfig::signal_limit() const {
    if (max_signals > 0) return static_cast<uint64_t>(max_signals);
    const uint64_t per_lambda = 4 * static_cast<uint64_t>(neurons);  // neurons <= 2^31
    const auto l = static_cast<uint64_t>(lambda);
    return l > UINT64_MAX / per_lambda ? UINT64_MAX : per_lambda * l;
}

namespace {

std::pair<Vec3f, Vec3f> bounding_box(const std::vector<Vec3f>& input) {
    if (input.empty()) throw Error("gng: empty input cloud");
    if (input.size() >= UINT32_MAX) throw Error("gng: more than 2^32 - 1 input points");
    Vec3f lo = input[0], hi = input[0];
    for (const auto& p : input) {
        if (!p.allFinite()) throw Error("gng: non-finite input point");
        lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
    }
    return {lo, hi};
}

}  // namespace

struct GngTrainer::Impl {
    const std::vector<Vec3f>& input;
    const GngConfig cfg;
    const float eps_b, eps_n;
    const double inv_decay;
    const uint64_t limit;
    std::mt19937_64 rng;
    const ExactModulo mod_n;  // rng() % input.size(), as uniform_index draws it
    // The next signals' input indices, drawn ahead so their points can be prefetched: a random
    // point of a 300k-point cloud is a cache miss that otherwise dominates a signal's cost.
    static constexpr size_t kAhead = 16;
    std::array<uint32_t, kAhead> upcoming{};
    std::array<uint32_t, kAhead> upcoming_cell{};  // grid cell of a signal 1..3 ahead
    size_t next_up = 0;
    std::vector<LinkList> adj;
    std::vector<uint32_t> age;  // per edge id
    std::vector<uint32_t> free_edges, orphans;
    uint64_t until_insert;  // signals left to the next t % lambda == 0 (no 64-bit division)
    MaxErrorHeap heap;      // holds the stored errors e_i
    GngGrid grid;
    double scale = 1.0;  // (1 - beta)^-t, rescaled by 2^-64 when above 2^64
    uint64_t t = 0, removed = 0;
    bool finished = false;

    Impl(const std::vector<Vec3f>& in, const GngConfig& c, uint64_t seed,
         std::pair<Vec3f, Vec3f> box)
        : input(in),
          cfg(c),
          eps_b(static_cast<float>(c.eps_b)),
          eps_n(static_cast<float>(c.eps_n)),
          inv_decay(1.0 / (1.0 - c.beta)),
          limit(c.signal_limit()),
          rng(seed),
          mod_n(in.size()),
          until_insert(static_cast<uint64_t>(c.lambda)),
          grid(box.first, box.second) {
        for (int i = 0; i < 2; ++i) add_neuron(input[uniform_index(rng, input.size())], 0.0);
        for (auto& u : upcoming) u = draw_signal();
    }

    uint32_t draw_signal() {
        const auto i = static_cast<uint32_t>(mod_n(rng()));  // = uniform_index(rng, size)
        __builtin_prefetch(input.data() + i);
        return i;
    }

    uint32_t add_neuron(const Vec3f& p, double error) {
        const auto id = static_cast<uint32_t>(adj.size());
        adj.emplace_back();
        heap.push(id, error);
        grid.insert(id, p);
        return id;
    }

    void add_edge(uint32_t a, uint32_t b) {
        uint32_t id = static_cast<uint32_t>(age.size());
        if (free_edges.empty()) {
            age.push_back(0);
        } else {
            id = free_edges.back();
            free_edges.pop_back();
            age[id] = 0;
        }
        adj[a].push_back({b, id});
        adj[b].push_back({a, id});
    }

    static void erase_link(LinkList& links, uint32_t edge) {
        for (uint32_t i = 0; i < links.size(); ++i)
            if (links[i].edge == edge) return links.erase_at(i);
    }

    void drop_edge(uint32_t a, size_t i) {  // the i-th link of neuron a
        const Link l = adj[a][i];
        adj[a].erase_at(i);
        erase_link(adj[l.nb], l.edge);
        free_edges.push_back(l.edge);
    }

    // Steps 4 and 5 but the removals, in one pass over the winner's links: move the winner and
    // its neighbours towards x, age the winner's edges, and give edge s1-s2 age 0 (created when
    // missing). True when an edge of s1 other than s1-s2 is now older than max_age, i.e. when
    // prune has work (s1-s2 and a created edge have age 0).
    bool adapt_and_connect(uint32_t s1, uint32_t s2, const Vec3f& x) {
        grid.move_toward(s1, x, eps_b);
        uint32_t s2_edge = UINT32_MAX;
        bool old = false;
        for (const Link& l : adj[s1]) {
            const uint32_t a = ++age[l.edge];
            grid.move_toward(l.nb, x, eps_n);
            if (l.nb == s2) {
                s2_edge = l.edge;
            } else {
                old |= a > cfg.max_age;
            }
        }
        if (s2_edge != UINT32_MAX) {
            age[s2_edge] = 0;
        } else {
            add_edge(s1, s2);
        }
        return old;
    }

    // Step 5: neuron k (isolated) goes; the last neuron takes its index.
    void remove_neuron(uint32_t k) {
        const auto last = static_cast<uint32_t>(adj.size() - 1);
        heap.remove(k);
        grid.remove(k);
        if (k != last) {
            adj[k] = std::move(adj[last]);
            for (const Link& l : adj[k]) {
                for (Link& m : adj[l.nb])
                    if (m.edge == l.edge) m.nb = k;
            }
            heap.rename(last, k);
            grid.rename(last, k);
        }
        adj.pop_back();
        ++removed;
    }

    uint32_t prune(uint32_t s1) {
        orphans.clear();
        for (size_t i = 0; i < adj[s1].size();) {
            const Link l = adj[s1][i];
            if (age[l.edge] <= cfg.max_age) {
                ++i;
                continue;
            }
            drop_edge(s1, i);
            if (adj[l.nb].empty()) orphans.push_back(l.nb);
        }
        std::sort(orphans.begin(), orphans.end(), std::greater<>());
        for (uint32_t k : orphans) remove_neuron(k);
        return static_cast<uint32_t>(orphans.size());
    }

    // Step 6: a neuron between q (largest error) and f (its neighbour of largest error).
    bool insert() {
        const uint32_t q = heap.top();
        if (adj[q].empty()) return false;
        size_t fi = 0;
        for (size_t i = 1; i < adj[q].size(); ++i) {
            const double a = heap.key(adj[q][i].nb), b = heap.key(adj[q][fi].nb);
            if (a > b || (a == b && adj[q][i].nb < adj[q][fi].nb)) fi = i;
        }
        const uint32_t f = adj[q][fi].nb;
        heap.multiply(q, cfg.alpha);
        heap.multiply(f, cfg.alpha);
        drop_edge(q, fi);
        const uint32_t r =
            add_neuron(gng_detail::midpoint(grid.position(q), grid.position(f)), heap.key(q));
        add_edge(q, r);
        add_edge(r, f);
        if (grid.wants_rebuild(adj.size())) grid.rebuild(adj.size());
        return true;
    }

    GngStep step() {
        GngStep s;
        s.signal = ++t;
        s.input_index = upcoming[next_up];  // the same stream as drawing it now
        upcoming[next_up] = draw_signal();
        next_up = (next_up + 1) % kAhead;
        const Vec3f& x = input[s.input_index];
        static_assert(LinkList::kLines == 2, "WinnerPrefetch fetches two lines of links");
        const gng_detail::WinnerPrefetch hint{reinterpret_cast<const char*>(adj.data()),
                                              sizeof(LinkList), heap.slots()};
        // The grid look-ahead (GngGrid::ahead_*): signal t+3's cell, t+2's first block, t+1's
        // guessed winner, so that each signal finds its cell and its winner's data in cache.
        const size_t a1 = next_up, a2 = (next_up + 1) % kAhead, a3 = (next_up + 2) % kAhead;
        upcoming_cell[a3] = grid.ahead_cell(input[upcoming[a3]]);
        grid.ahead_block(upcoming_cell[a2]);
        grid.ahead_guess(upcoming_cell[a1], input[upcoming[a1]], hint);
        const gng_detail::NearestTwo nt = grid.nearest_two(x, hint);
        s.winner = nt.first, s.second = nt.second, s.winner_sq_dist = nt.d2_first;
        for (const Link& l : adj[s.winner]) {  // their data arrives while the heap works
            grid.prefetch(l.nb);
            __builtin_prefetch(age.data() + l.edge);
        }
        heap.add(s.winner, static_cast<double>(nt.d2_first) * scale);  // step 3
        if (adapt_and_connect(s.winner, s.second, x)) s.removed = prune(s.winner);
        if (--until_insert == 0) {  // t % lambda == 0
            until_insert = static_cast<uint64_t>(cfg.lambda);
            if (adj.size() < static_cast<size_t>(cfg.neurons)) s.inserted = insert();
            if (adj.size() >= static_cast<size_t>(cfg.neurons)) finished = true;
        }
        scale *= inv_decay;  // step 7, lazily
        if (scale > gng_detail::kRescaleAbove) {
            scale *= gng_detail::kRescaleBy;
            heap.scale_all(gng_detail::kRescaleBy);
        }
        if (t >= limit) finished = true;
        return s;
    }
};

GngTrainer::GngTrainer(const std::vector<Vec3f>& input, const GngConfig& cfg, uint64_t seed) {
    cfg.check();
    impl_ = std::make_unique<Impl>(input, cfg, seed, bounding_box(input));
}
GngTrainer::~GngTrainer() = default;
bool GngTrainer::done() const { return impl_->finished; }
GngStep GngTrainer::step() { return impl_->step(); }
size_t GngTrainer::size() const { return impl_->adj.size(); }
uint64_t GngTrainer::signals() const { return impl_->t; }
std::vector<Vec3f> GngTrainer::positions() const { return impl_->grid.positions(size()); }
double GngTrainer::error_scale() const { return impl_->scale; }
size_t GngTrainer::grid_cells() const { return impl_->grid.cells(); }

std::pair<uint32_t, uint32_t> GngTrainer::nearest_two(const Vec3f& x) const {
    const auto nt = impl_->grid.nearest_two(x);
    return {nt.first, nt.second};
}

GngNetwork GngTrainer::network() const {
    GngNetwork net;
    net.positions = positions();
    for (uint32_t a = 0; a < impl_->adj.size(); ++a) {
        net.errors.push_back(impl_->heap.key(a) / impl_->scale);
        for (const auto& l : impl_->adj[a])
            if (a < l.nb) net.edges.emplace_back(a, l.nb);
    }
    std::sort(net.edges.begin(), net.edges.end());
    net.signals_used = impl_->t;
    net.neurons_removed = impl_->removed;
    return net;
}

GngNetwork grow_gng(const std::vector<Vec3f>& input, const GngConfig& cfg, uint64_t seed) {
    GngTrainer trainer(input, cfg, seed);
    while (!trainer.done()) trainer.step();
    return trainer.network();
}

}  // namespace pcb
