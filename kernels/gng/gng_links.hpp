// A neuron's links (neighbour, edge id) for the fast GNG: up to 14 inline, in the same two cache
// lines (128 bytes, aligned) as the count, so a winner's neighbours cost two lines fetched in
// parallel instead of a vector header and a dependent separate allocation; larger degrees
// (volumes, noisy data) move to the heap. (Six inline, one line, was too few: a surface network's
// mean degree is ~6.4 and a list that once grew stays on the heap, so most winners paid a second,
// dependent cache miss.)
#pragma once

#include <algorithm>
#include <cstdint>
#include <memory>

namespace pcb::gng_detail {

struct Link {
    uint32_t nb, edge;
};

class alignas(64) LinkList {
public:
    static constexpr size_t kLines = 2;  // cache lines of the inline part (for prefetches)
    uint32_t size() const { return size_; }
    bool empty() const { return size_ == 0; }
    Link* begin() { return data(); }
    Link* end() { return data() + size_; }
    const Link* begin() const { return data(); }
    const Link* end() const { return data() + size_; }
    Link& operator[](size_t i) { return data()[i]; }
    const Link& operator[](size_t i) const { return data()[i]; }

    void push_back(Link l) {
        if (size_ == capacity()) grow();
        data()[size_++] = l;
    }
    /// Removes entry i; the last entry takes its place.
    void erase_at(size_t i) {
        data()[i] = data()[size_ - 1];
        --size_;
    }

private:
    static constexpr uint32_t kInline = 14;
    uint32_t capacity() const { return heap_ ? heap_cap_ : kInline; }
    Link* data() { return heap_ ? heap_.get() : inline_; }
    const Link* data() const { return heap_ ? heap_.get() : inline_; }
    void grow() {
        const uint32_t cap = 2 * capacity();
        std::unique_ptr<Link[]> bigger(new Link[cap]);
        std::copy(begin(), end(), bigger.get());
        heap_ = std::move(bigger);
        heap_cap_ = cap;
    }

    uint32_t size_ = 0, heap_cap_ = 0;
    Link inline_[kInline];
    std::unique_ptr<Link[]> heap_;
};
static_assert(sizeof(LinkList) == 64 * LinkList::kLines, "inline links fill whole cache lines");

}  // namespace pcb::gng_detail
