// Naive twin of the fast GNG (kernels/gng/gng.hpp), written from Fritzke's (1995) steps as
// that header defines them: a linear scan for the two nearest neurons, a linear argmax for the
// insertion, per-neuron maps (neighbour -> age) for the edges. Decay is eager (E *= 1 - beta for
// every neuron, every signal) or the fast network's lazy scheme (one global scale), so tests can
// compare either the real bookkeeping difference or bit for bit. Shared with bench_gng.
#pragma once

#include <algorithm>
#include <functional>
#include <map>
#include <random>
#include <tuple>
#include <utility>
#include <vector>

#include "core/random.hpp"
#include "kernels/gng/gng.hpp"

namespace pcb::test {

// The twin's own arithmetic, written from the formulas of kernels/gng/gng.hpp (not calling
// its helpers), in the same float operation order so that a bit-for-bit comparison is possible.
namespace naive {
inline float sq_dist(const Vec3f& a, const Vec3f& b) {
    const float dx = a.x() - b.x(), dy = a.y() - b.y(), dz = a.z() - b.z();
    return dx * dx + dy * dy + dz * dz;
}
inline Vec3f move_toward(const Vec3f& w, const Vec3f& x, float eps) {  // w + eps (x - w)
    return Vec3f(w.x() + eps * (x.x() - w.x()), w.y() + eps * (x.y() - w.y()),
                 w.z() + eps * (x.z() - w.z()));
}
inline Vec3f midpoint(const Vec3f& a, const Vec3f& b) {  // (a + b) / 2
    return Vec3f((a.x() + b.x()) * 0.5f, (a.y() + b.y()) * 0.5f, (a.z() + b.z()) * 0.5f);
}
constexpr double kRescaleAbove = 18446744073709551616.0;  // 2^64
constexpr double kRescaleBy = 1.0 / 18446744073709551616.0;
// max_signals, or 4 * neurons * lambda when 0 (gng.hpp GngConfig::signal_limit's rule).
inline uint64_t signal_limit(const GngConfig& c) {
    return c.max_signals > 0
               ? static_cast<uint64_t>(c.max_signals)
               : 4 * static_cast<uint64_t>(c.neurons) * static_cast<uint64_t>(c.lambda);
}
}  // namespace naive

class NaiveGng {
public:
    NaiveGng(const std::vector<Vec3f>& input, const GngConfig& cfg, uint64_t seed, bool lazy)
        : input_(input), cfg_(cfg), lazy_(lazy), rng_(seed) {
        cfg.check();
        for (int i = 0; i < 2; ++i) add_neuron(input_[uniform_index(rng_, input_.size())], 0.0);
    }

    /// Lexicographic minimum of (sq_dist, index), then the next one.
    static std::pair<uint32_t, uint32_t> nearest_two(const std::vector<Vec3f>& pos,
                                                     const Vec3f& x) {
        uint32_t a = 0, b = 1;
        float da = naive::sq_dist(x, pos[0]), db = naive::sq_dist(x, pos[1]);
        if (db < da) std::swap(a, b), std::swap(da, db);
        for (uint32_t i = 2; i < pos.size(); ++i) {  // i > a, b: a tie never moves i up
            const float d = naive::sq_dist(x, pos[i]);
            if (d < da) {
                b = a, db = da, a = i, da = d;
            } else if (d < db) {
                b = i, db = d;
            }
        }
        return {a, b};
    }

    bool done() const { return done_; }
    size_t size() const { return pos_.size(); }
    const std::vector<Vec3f>& positions() const { return pos_; }
    double stored_error(uint32_t i) const { return e_[i]; }
    double error_scale() const { return scale_; }

    GngStep step() {
        GngStep s;
        s.signal = ++t_;
        s.input_index = static_cast<uint32_t>(uniform_index(rng_, input_.size()));
        const Vec3f& x = input_[s.input_index];
        std::tie(s.winner, s.second) = nearest_two(pos_, x);
        const uint32_t s1 = s.winner, s2 = s.second;
        s.winner_sq_dist = naive::sq_dist(x, pos_[s1]);
        e_[s1] += static_cast<double>(s.winner_sq_dist) * scale_;
        pos_[s1] = naive::move_toward(pos_[s1], x, static_cast<float>(cfg_.eps_b));
        for (auto& [n, age] : adj_[s1]) {
            ++age, ++adj_[n][s1];
            pos_[n] = naive::move_toward(pos_[n], x, static_cast<float>(cfg_.eps_n));
        }
        adj_[s1][s2] = 0, adj_[s2][s1] = 0;
        s.removed = prune(s1);
        if (t_ % static_cast<uint64_t>(cfg_.lambda) == 0) {
            if (size() < static_cast<size_t>(cfg_.neurons)) s.inserted = insert();
            if (size() >= static_cast<size_t>(cfg_.neurons)) done_ = true;
        }
        decay();
        if (t_ >= naive::signal_limit(cfg_)) done_ = true;
        return s;
    }

    GngNetwork network() const {
        GngNetwork net;
        net.positions = pos_;
        for (uint32_t a = 0; a < size(); ++a) {
            net.errors.push_back(e_[a] / scale_);
            for (const auto& [b, age] : adj_[a])
                if (a < b) net.edges.emplace_back(a, b);
        }
        net.signals_used = t_;
        net.neurons_removed = removed_;
        return net;
    }

private:
    void add_neuron(const Vec3f& p, double e) {
        pos_.push_back(p);
        e_.push_back(e);
        adj_.emplace_back();
    }

    uint32_t prune(uint32_t s1) {
        std::vector<uint32_t> orphans;
        for (auto it = adj_[s1].begin(); it != adj_[s1].end();) {
            if (it->second <= cfg_.max_age) {
                ++it;
                continue;
            }
            const uint32_t n = it->first;
            adj_[n].erase(s1);
            it = adj_[s1].erase(it);
            if (adj_[n].empty()) orphans.push_back(n);
        }
        std::sort(orphans.begin(), orphans.end(), std::greater<>());
        for (uint32_t k : orphans) remove_neuron(k);
        removed_ += orphans.size();
        return static_cast<uint32_t>(orphans.size());
    }

    void remove_neuron(uint32_t k) {  // isolated; the last neuron takes index k
        const auto last = static_cast<uint32_t>(size() - 1);
        if (k != last) {
            pos_[k] = pos_[last], e_[k] = e_[last], adj_[k] = adj_[last];
            for (const auto& [n, age] : adj_[k]) {
                adj_[n].erase(last);
                adj_[n][k] = age;
            }
        }
        pos_.pop_back(), e_.pop_back(), adj_.pop_back();
    }

    static uint32_t argmax(const std::vector<double>& e, const std::vector<uint32_t>& among) {
        uint32_t best = among[0];
        for (uint32_t i : among)
            if (e[i] > e[best] || (e[i] == e[best] && i < best)) best = i;
        return best;
    }

    bool insert() {
        std::vector<uint32_t> all(size());
        for (uint32_t i = 0; i < size(); ++i) all[i] = i;
        const uint32_t q = argmax(e_, all);
        if (adj_[q].empty()) return false;
        std::vector<uint32_t> nbs;
        for (const auto& kv : adj_[q]) nbs.push_back(kv.first);
        const uint32_t f = argmax(e_, nbs);
        e_[q] *= cfg_.alpha, e_[f] *= cfg_.alpha;
        const auto r = static_cast<uint32_t>(size());
        add_neuron(naive::midpoint(pos_[q], pos_[f]), e_[q]);
        adj_[q].erase(f), adj_[f].erase(q);
        adj_[q][r] = adj_[r][q] = adj_[r][f] = adj_[f][r] = 0;
        return true;
    }

    void decay() {
        if (!lazy_) {
            for (double& e : e_) e *= 1.0 - cfg_.beta;
            return;
        }
        scale_ *= 1.0 / (1.0 - cfg_.beta);
        if (scale_ > naive::kRescaleAbove) {
            scale_ *= naive::kRescaleBy;
            for (double& e : e_) e *= naive::kRescaleBy;
        }
    }

    const std::vector<Vec3f>& input_;
    GngConfig cfg_;
    bool lazy_;
    std::mt19937_64 rng_;
    std::vector<Vec3f> pos_;
    std::vector<double> e_;
    std::vector<std::map<uint32_t, uint32_t>> adj_;  // neighbour -> edge age, both directions
    double scale_ = 1.0;
    uint64_t t_ = 0, removed_ = 0;
    bool done_ = false;
};

}  // namespace pcb::test
