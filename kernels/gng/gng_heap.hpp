// Indexed binary max-heap of the neurons' stored errors (Fišer et al. 2013): the
// insertion step reads its top in O(1); a winner's error increment is a sift-up. Entries order by
// (key descending, id ascending), a strict total order, so the top is exactly the neuron a
// linear argmax with ties to the lower index would pick. The keys live here only.
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

namespace pcb::gng_detail {

class MaxErrorHeap {
public:
    size_t size() const { return heap_.size(); }
    uint32_t top() const { return heap_[0].id; }
    double key(uint32_t id) const { return heap_[slot_[id]].key; }
    const uint32_t* slots() const { return slot_.data(); }  // id -> position, for prefetches

    void push(uint32_t id, double key) {
        if (slot_.size() <= id) slot_.resize(id + 1);
        heap_.push_back({key, id});
        sift_up(heap_.size() - 1);
    }
    void add(uint32_t id, double delta) {  // delta >= 0
        const size_t i = slot_[id];
        heap_[i].key += delta;
        sift_up(i);
    }
    void multiply(uint32_t id, double factor) {  // 0 <= factor <= 1
        const size_t i = slot_[id];
        heap_[i].key *= factor;
        sift_down(i);
    }
    void remove(uint32_t id) {
        const size_t i = slot_[id];
        heap_[i] = heap_.back();
        heap_.pop_back();
        if (i < heap_.size()) {
            slot_[heap_[i].id] = static_cast<uint32_t>(i);
            fix(i);
        }
    }
    /// Neuron `from` now has id `to` (to < from, to's old entry removed before).
    void rename(uint32_t from, uint32_t to) {
        const size_t i = slot_[from];
        heap_[i].id = to;
        slot_[to] = static_cast<uint32_t>(i);
        fix(i);
    }
    /// Multiplies every key by `factor` (a power of two) and restores the heap order: rounding
    /// of subnormal keys may create ties that the id order then has to settle.
    void scale_all(double factor) {
        for (auto& e : heap_) e.key *= factor;
        for (size_t i = heap_.size() / 2; i-- > 0;) sift_down(i);
    }

private:
    struct Entry {
        double key;
        uint32_t id;
    };
    static bool before(const Entry& a, const Entry& b) {
        return a.key > b.key || (a.key == b.key && a.id < b.id);
    }
    void place(size_t i, const Entry& e) {
        heap_[i] = e;
        slot_[e.id] = static_cast<uint32_t>(i);
    }
    void sift_up(size_t i) {
        const Entry e = heap_[i];
        while (i > 0) {
            const size_t parent = (i - 1) / 2;
            if (!before(e, heap_[parent])) break;
            place(i, heap_[parent]);
            i = parent;
        }
        place(i, e);
    }
    void sift_down(size_t i) {
        const Entry e = heap_[i];
        const size_t n = heap_.size();
        for (;;) {
            size_t child = 2 * i + 1;
            if (child >= n) break;
            if (child + 1 < n && before(heap_[child + 1], heap_[child])) ++child;
            if (!before(heap_[child], e)) break;
            place(i, heap_[child]);
            i = child;
        }
        place(i, e);
    }
    void fix(size_t i) {  // after an arbitrary key or id change at i
        const uint32_t id = heap_[i].id;
        sift_up(i);
        if (slot_[id] == i) sift_down(i);
    }

    std::vector<Entry> heap_;
    std::vector<uint32_t> slot_;  // id -> position in heap_
};

}  // namespace pcb::gng_detail
